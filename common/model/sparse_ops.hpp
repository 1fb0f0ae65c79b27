#pragma once
// Plain records of a SparseProgram (model/sparse_program.hpp), shared with the planner's
// per-instruction-set kernel files, which include nothing with inline functions.

#include <cstdint>

namespace sindyrl {

// The most velocities a mass-matrix program may have: the fused kernel solves M·ẇ = r by
// Cramer's rule, written out for nv ≤ 3.
constexpr int32_t kKernelMaxVelocities = 3;

struct SparseOp {
  enum Kind : int32_t { kMul, kSin, kCos, kSinCos };
  Kind kind = kMul;
  int32_t dst = 0;  // kSinCos: sin(a) into dst, cos(a) into b
  int32_t a = 0;
  int32_t b = 0;  // kMul: dst = a·b
};

// A term with a nonzero coefficient: its slot, its library column (for the ensemble tables).
struct SparseNonzero {
  int32_t slot = 0;
  int32_t term = 0;
  double coef = 0.0;
};

// State i's output: bias + Σ coef·slot over nonzeros[begin, begin + count).
struct SparseOutput {
  int32_t begin = 0, count = 0;
  double bias = 0.0;
  int32_t bias_term = -1;  // the constant term's library column if this output uses it
};

}  // namespace sindyrl
