#pragma once
// The infinite-horizon discrete LQR: minimise Σ_k x_kᵀQx_k + u_kᵀRu_k subject to
// x_{k+1} = A·x_k + B·u_k (deviations from an operating point). P is the stabilizing solution of
// the discrete algebraic Riccati equation
//   P = Q + AᵀPA − AᵀPB·(R + BᵀPB)⁻¹·BᵀPA,   K = (R + BᵀPB)⁻¹·BᵀPA,   u = −K·x.
//
// Solved by the structured doubling algorithm (Chu, Fan, Lin & Wang 2004): H_k is the cost of
// 2^k steps, so it converges quadratically where the plain recursion crawls at the closed loop's
// rate (ρ² per step, ≈ 1 for a small dt). The answer is refused, never returned blown up or NaN,
// when the doubling does not settle within a bound, when P grows without bound (an unstable mode
// the actions cannot reach and Q weights), when the Riccati residual is not small, or when the
// closed loop A − BK has spectral radius ≥ 1 (such a mode that Q does not weight).

#include <Eigen/Dense>
#include <string>

#include "core/error.hpp"

namespace sindyrl {

struct LqrOptions {
  int max_doublings = 64;       // 2^64 steps: far past any horizon that has not converged
  double tolerance = 1e-13;     // ‖ΔP‖ ≤ tolerance·‖P‖ (max norms) ends the doubling
  double max_growth = 1e15;     // ‖P‖ > max_growth·max(1, ‖Q‖, ‖R‖): diverged
  double max_residual = 1e-8;   // Riccati residual relative to max(1, ‖P‖)
  double stable_margin = 1e-9;  // the closed loop's spectral radius must be < 1 − this
};

struct LqrResult {
  Eigen::MatrixXd k;  // nu × nx
  Eigen::MatrixXd p;  // nx × nx, symmetric positive semidefinite
  // Eigenvalues of A − BK, by decreasing modulus (ties: larger real part, then imaginary).
  Eigen::VectorXcd closed_loop_eigenvalues;
  double spectral_radius = 0.0;
  int doublings = 0;
  double residual = 0.0;  // max |DARE residual| / max(1, ‖P‖)
};

// A (nx × nx), B (nx × nu), Q (nx × nx, symmetric PSD), R (nu × nu, symmetric PD), finite.
// Error(kNoSolution) with the reason when there is no stabilizing solution (see above);
// Error(kInternal) for shapes that do not fit (callers check Q and R with CheckWeightMatrix).
LqrResult SolveDiscreteLqr(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                           const Eigen::MatrixXd& q, const Eigen::MatrixXd& r,
                           const LqrOptions& options = {});

// What is wrong with a weight matrix, or nothing: not symmetric (within 1e-10 of its largest
// entry), or an eigenvalue below 0 (positive semidefinite, Q) or not above 0 (definite, R),
// both within 1e-12 of the largest |eigenvalue|. field names the matrix in the sentence
// ("Q is not symmetric: Q[0][1] = 1 but Q[1][0] = 2").
Issue CheckWeightMatrix(const Eigen::MatrixXd& m, const std::string& field, bool definite);

}  // namespace sindyrl
