#pragma once
// The library terms a Ξ uses, as a straight-line program over a block of rows: the fused
// rollout kernel's view of a SparseModel (planner/rollout_kernel.hpp). Slots 0 … nx+nu−1 hold
// the variables (states, then actions); the ops fill the slots after them with sin/cos of
// variables and with products; state i's output is bias_i + Σ coef·slot over its nonzeros, in
// library order. Terms no output uses are not computed, and zero coefficients are not summed.
//
// A term's product is formed factor by factor, left to right, with each power written out
// (x²·y = (x·x)·y), as FeatureLibrary::Evaluate forms it, so a polynomial term has the bits of
// the library's Θ column. Common prefixes are computed once ("x y" serves "x y" and "x y z").

#include <Eigen/Dense>
#include <cstdint>
#include <vector>

#include "library/feature_library.hpp"
#include "model/sparse_ops.hpp"

namespace sindyrl {

struct SparseProgram {
  using Op = SparseOp;
  using Nonzero = SparseNonzero;
  using Output = SparseOutput;

  int nx = 0, nu = 0;
  int features = 0;  // library columns (the coefficient tables' row length)
  int slots = 0;     // nx + nu + temporaries
  std::vector<Op> ops;
  std::vector<Output> outputs;  // one per state (and M's entries, below)
  std::vector<Nonzero> nonzeros;

  // A mass-matrix model (mechanics/mass_matrix_model.hpp) has nv > 0: the velocity states'
  // outputs are r, outputs nx … nx + nv² − 1 are M's entries row-major, and the derivative of
  // velocity state velocities[i] is (M⁻¹·r)ᵢ. The kinematic rows are ordinary outputs.
  int nv = 0;
  std::vector<int32_t> velocities;
};

// coefficients: nx × library.size(). Terms whose coefficient is 0 in every row are left out.
SparseProgram CompileSparseProgram(const FeatureLibrary& library,
                                   const Eigen::MatrixXd& coefficients, int nx, int nu);

// A mass-matrix model's program: coefficients holds nx + nv² rows (the right-hand side of every
// state, then M's entries row-major over the same library), velocities the nv velocity states.
SparseProgram CompileSolvedProgram(const FeatureLibrary& library,
                                   const Eigen::MatrixXd& coefficients, int nx, int nu,
                                   const std::vector<int32_t>& velocities);

// For several coefficient sets over one library (an ensemble's members): the terms any of them
// uses, with every (state, term) pair that is nonzero in some member. The nonzeros' coef and the
// biases are left 0: a kernel that reads member m's coefficient of (state i, term j) reads it
// from a table, members[m](i, j) at m·nx·features + i·features + j.
// With velocities, each member holds nx + nv² rows as CompileSolvedProgram's, and so does the
// table: m·(nx + nv²)·features + i·features + j.
SparseProgram CompileUnionProgram(const FeatureLibrary& library,
                                  const std::vector<Eigen::MatrixXd>& members, int nx, int nu,
                                  const std::vector<int32_t>& velocities = {});

}  // namespace sindyrl
