#pragma once
// What the fused rollout kernel (planner/rollout_kernel.hpp) needs of a model, compiled once
// when the model is built: its straight-line programs. A model that has one (sparse models of
// either form) is rolled out by the kernel; any other by its Derivative.

#include <vector>

#include "model/sparse_program.hpp"

namespace sindyrl {

struct KernelForm {
  const SparseProgram* program = nullptr;     // the served model (an ensemble's aggregate)
  std::vector<const SparseProgram*> members;  // member m's own
  // With members: every member's terms as one program, their coefficients from the table
  // (member m's output i, term j at m·outputs·features + i·features + j; outputs as the
  // program's, SparseProgram).
  const SparseProgram* union_program = nullptr;
  const std::vector<double>* member_table = nullptr;
};

}  // namespace sindyrl
