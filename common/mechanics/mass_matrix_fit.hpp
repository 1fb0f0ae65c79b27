#pragma once
// Fitting a mass-matrix model (mass_matrix_model.hpp): each velocity row i by the session's
// optimizer (STLSQ for sindy, ridge for ls) as
//   ẇᵢ = −Σ_{j≠i} Σₖ a_ijk·ẇⱼ·φₖ(q) + Σₘ b_im·ψₘ(q, w, u),
// ẇ being the derivative target's velocity columns; the kinematic rows are exact. Then the
// guard: over a grid of `guard_points` per angle on the angle torus, the smallest det M must
// be at least guard_ratio of the largest (and the largest > 0), else the fit is refused: a
// singular M inside the state space makes rollouts and derivatives blow up there.

#include <Eigen/Dense>
#include <memory>
#include <optional>
#include <string>

#include "mechanics/mass_matrix_model.hpp"
#include "optimizer/ensemble.hpp"
#include "optimizer/gram_stlsq.hpp"

namespace sindyrl {

struct MassMatrixFitOptions {
  ModelKind kind = ModelKind::kSindy;  // sindy or ls
  StlsqOptions stlsq;
  RidgeOptions ridge;
  int guard_points = 16;
  double guard_ratio = 1e-3;
};

// x: the library's points (n × nx: the state, or the midpoint), u: n × nu, y: the targets
// (n × nx; only the velocity columns are read), weights: n row weights (empty: all 1). Throws
// Error(kNotReady) with the guard's numbers when the fit is refused.
std::shared_ptr<const MassMatrixModel> FitMassMatrix(
    MassMatrixBasisPtr basis, const Eigen::MatrixXd& x, const Eigen::MatrixXd& u,
    const Eigen::MatrixXd& y, const Eigen::VectorXd& weights, const MassMatrixFitOptions& options);

// The form's distinct regression columns, the union of every velocity row's: −ẇⱼ·φₖ for every
// j and k (column j·K + k; row i's own block is its target times −φₖ, which it does not use),
// then ψ (column nv·K + m), against the targets ẇ (n × nv, in velocity order). Their Gram
// matrix holds each row's as a submatrix, so running statistics of these columns
// (replay/window_stats.hpp) serve every row's least squares.
int MassMatrixColumnCount(const MassMatrixBasis& basis);
void MassMatrixColumns(const MassMatrixBasis& basis, const Eigen::MatrixXd& x,
                       const Eigen::MatrixXd& u, const Eigen::MatrixXd& y, Eigen::MatrixXd* theta,
                       Eigen::MatrixXd* targets);

// FitMassMatrix with every row's least squares on its submatrix of `stats`, the statistics of
// MassMatrixColumns over the same rows with the weights applied (drift: theirs). A row fit
// the Gram conditions refuse (optimizer/gram_stlsq.hpp: STLSQ's support condition, ls's rule)
// is fitted from x, u, y, weights as FitMassMatrix fits it; they also give the rmse. The
// model equals FitMassMatrix's to ~1e-9. data_fits, when given: how many row fits went to
// the data.
std::shared_ptr<const MassMatrixModel> FitMassMatrixFromStats(
    MassMatrixBasisPtr basis, const GramStats& stats, double drift, const Eigen::MatrixXd& x,
    const Eigen::MatrixXd& u, const Eigen::MatrixXd& y, const Eigen::VectorXd& weights,
    const MassMatrixFitOptions& options, int* data_fits = nullptr);

// An ensemble (model.ensemble, without library_ensemble): member m fitted by FitMassMatrix on
// rows[m] (indices into x, u, y, weights); the served A and Ξ are the members' element-wise
// median or mean. A member or the aggregate the guard refuses refuses the whole fit.
std::shared_ptr<const MassMatrixModel> FitMassMatrixEnsemble(
    MassMatrixBasisPtr basis, const Eigen::MatrixXd& x, const Eigen::MatrixXd& u,
    const Eigen::MatrixXd& y, const Eigen::VectorXd& weights, const MassMatrixFitOptions& options,
    const std::vector<std::vector<int64_t>>& rows, EnsembleAggregate aggregate);

// Why the guard refuses this model (a sentence), or nothing when it passes.
std::optional<std::string> MassMatrixGuard(const MassMatrixModel& model, int points = 16,
                                           double ratio = 1e-3);

}  // namespace sindyrl
