#include "mechanics/mass_matrix_fit.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>

#include "core/error.hpp"
#include "optimizer/gram_stlsq.hpp"

namespace sindyrl {
namespace {

struct RowFit {
  Eigen::RowVectorXd lhs;  // nv·K: block j is a_ij (block i zero)
  Eigen::RowVectorXd rhs;  // |ψ|
  int iterations = 0;
};

// Fits row i on its left-hand columns that `allowed` (nv·K) keeps; the fit on the row's
// regression or on its part of the statistics (FitMassMatrixFromStats).
using RowSolver = std::function<RowFit(int i, const std::vector<bool>& allowed)>;

// Row i's left-hand columns (indices into nv·K): those `allowed` keeps, (j, k) order, j ≠ i.
std::vector<int> RowLhs(const MassMatrixBasis& b, int i, const std::vector<bool>& allowed) {
  const int k = b.trig_size();
  std::vector<int> cols;
  for (int c = 0; c < b.nv() * k; ++c) {
    if (c / k != i && allowed[static_cast<size_t>(c)]) cols.push_back(c);
  }
  return cols;
}

// A row's fit over its columns (`lhs`, then ψ) back in the model's layout.
RowFit Unpack(const MassMatrixBasis& b, const std::vector<int>& lhs, const FitResult& f) {
  const auto m = static_cast<Eigen::Index>(lhs.size());
  RowFit out{Eigen::RowVectorXd::Zero(b.nv() * b.trig_size()),
             f.coefficients.row(0).tail(b.force_size()), f.iterations};
  for (Eigen::Index c = 0; c < m; ++c) out.lhs(lhs[static_cast<size_t>(c)]) = f.coefficients(0, c);
  return out;
}

// The regressors of the data: φ and ψ at the points, √weights.
struct RowData {
  RowData(const MassMatrixBasis& b, const Eigen::MatrixXd& x, const Eigen::MatrixXd& u,
          const Eigen::MatrixXd& y, const Eigen::VectorXd& weights)
      : y(y) {
    // φ and ψ allocated before √weights: the other order faults a third more heap pages, and
    // a cart-pole fit took 40 % longer.
    b.trig().Evaluate(x, u, &phi);
    b.force().Evaluate(x, u, &psi);
    sw = weights.size() == x.rows() ? weights.cwiseSqrt().eval() : Eigen::VectorXd::Ones(x.rows());
  }
  const Eigen::MatrixXd& y;
  Eigen::MatrixXd phi, psi;
  Eigen::VectorXd sw;
};

// Row i by the session's optimizer on the regression built from the data.
RowFit FitRow(const MassMatrixBasis& b, int i, const RowData& d, const std::vector<bool>& allowed,
              const MassMatrixFitOptions& options) {
  const int k = b.trig_size();
  const std::vector<int> cols = RowLhs(b, i, allowed);
  const auto m = static_cast<Eigen::Index>(cols.size());
  Eigen::MatrixXd theta(d.phi.rows(), m + d.psi.cols());
  for (Eigen::Index c = 0; c < m; ++c) {
    const int col = cols[static_cast<size_t>(c)];
    theta.col(c) = -(d.y.col(b.velocity(col / k)).array() * d.phi.col(col % k).array()).matrix();
  }
  theta.rightCols(d.psi.cols()) = d.psi;
  theta = d.sw.asDiagonal() * theta;
  const Eigen::MatrixXd target = d.sw.cwiseProduct(d.y.col(b.velocity(i)));
  // From the row's Gram matrix where that agrees with the exact fit (gram_stlsq.hpp's rule):
  // STLSQ's repeated least squares then cost a p × p solve each instead of an n × p one.
  const GramStats stats = GramStats::FromData(theta, target);
  std::optional<FitResult> gram = options.kind == ModelKind::kLs
                                      ? TryFitRidgeGram(stats, options.ridge)
                                      : TryFitStlsqGram(stats, options.stlsq);
  const FitResult f = gram                             ? *gram
                      : options.kind == ModelKind::kLs ? FitRidge(theta, target, options.ridge)
                                                       : FitStlsq(theta, target, options.stlsq);
  return Unpack(b, cols, f);
}

// The symmetric-support rule. A mechanical M is D·S with S symmetric and D = diag(1/S_ii)
// (the fixed diagonal), so a_ij and a_ji use the same φ terms. Without the rule a row is not
// identifiable: whenever det M and adj(M)·r lie in the libraries (the cart-pole's
// (1 − 0.375 c²)·ẍ = ...), row i may add any multiple of row j's reduced equation, and the
// noise of a finite-difference target picks one (θ̈ + 0.78 ẍ + 2.98 c·ẍ − 0.27 c²·ẍ = ...).
// Each pair keeps the φ terms both rows use; rows that lose a term are refitted on what stays.
// Returns whether any row was refitted.
bool ApplySymmetricSupport(const MassMatrixBasis& b, std::vector<RowFit>* rows,
                           std::vector<std::vector<bool>>* allowed, std::vector<bool>* refit) {
  const int nv = b.nv(), k = b.trig_size();
  bool any = false;
  for (int i = 0; i < nv; ++i) {
    for (int j = 0; j < nv; ++j) {
      if (j == i) continue;
      for (int t = 0; t < k; ++t) {
        const bool both = (*rows)[static_cast<size_t>(i)].lhs(j * k + t) != 0.0 &&
                          (*rows)[static_cast<size_t>(j)].lhs(i * k + t) != 0.0;
        if (both) continue;
        if ((*rows)[static_cast<size_t>(i)].lhs(j * k + t) != 0.0) {
          (*refit)[static_cast<size_t>(i)] = true;
          any = true;
        }
        (*allowed)[static_cast<size_t>(i)][static_cast<size_t>(j * k + t)] = false;
      }
    }
  }
  return any;
}

// The finished model: nonzero, support and samples from the coefficients, refused when not
// finite or by the guard, then the rmse of ẋ itself (M⁻¹·r against the targets, per state,
// unweighted, on every row) and the seconds since `start`.
std::shared_ptr<const MassMatrixModel> Publish(
    const MassMatrixFitOptions& options, MassMatrixBasisPtr basis, Eigen::MatrixXd mass,
    FitResult fit, const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
    std::vector<std::shared_ptr<const MassMatrixModel>> members,
    std::chrono::steady_clock::time_point start) {
  const Eigen::Index n = x.rows();
  // The fitted terms, both sides; the kinematics are not fitted.
  fit.nonzero = static_cast<int>((mass.array() != 0.0).count());
  for (int i = 0; i < basis->nv(); ++i) {
    fit.nonzero +=
        static_cast<int>((fit.coefficients.row(basis->velocity(i)).array() != 0.0).count());
  }
  fit.support = (fit.coefficients.array() != 0.0).matrix();
  fit.samples = static_cast<int>(n);
  if (!mass.allFinite() || !fit.coefficients.allFinite()) {
    throw Error(ErrorCode::kNotReady,
                "the mass-matrix fit produced non-finite coefficients; the fit was refused and "
                "the previous model kept");
  }
  auto model = std::make_shared<MassMatrixModel>(options.kind, basis, mass, fit);
  if (std::optional<std::string> why =
          MassMatrixGuard(*model, options.guard_points, options.guard_ratio)) {
    throw Error(ErrorCode::kNotReady, *why);
  }
  ModelScratch scratch;
  Eigen::MatrixXd xdot;
  model->Derivative(x, u, 0.0, &xdot, &scratch);
  fit.rmse = ((xdot - y).colwise().squaredNorm() / std::max<double>(1.0, static_cast<double>(n)))
                 .cwiseSqrt()
                 .transpose();
  fit.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return std::make_shared<const MassMatrixModel>(options.kind, std::move(basis), std::move(mass),
                                                 std::move(fit), std::move(members));
}

// Every velocity row by `solve`, the symmetric-support passes, the exact kinematic rows, then
// the published model.
std::shared_ptr<const MassMatrixModel> Solve(MassMatrixBasisPtr basis, const RowSolver& solve,
                                             const Eigen::MatrixXd& x, const Eigen::MatrixXd& u,
                                             const Eigen::MatrixXd& y,
                                             const MassMatrixFitOptions& options,
                                             std::chrono::steady_clock::time_point start) {
  const MassMatrixBasis& b = *basis;
  const int nv = b.nv(), k = b.trig_size(), p = b.force_size(), nx = b.state_dim();
  std::vector<std::vector<bool>> allowed(static_cast<size_t>(nv),
                                         std::vector<bool>(static_cast<size_t>(nv * k), true));
  std::vector<RowFit> rows;
  for (int i = 0; i < nv; ++i) rows.push_back(solve(i, allowed[static_cast<size_t>(i)]));
  // ls keeps every term, so only STLSQ's supports can disagree; each pass only removes terms.
  for (int pass = 0; options.kind == ModelKind::kSindy && pass <= nv; ++pass) {
    std::vector<bool> refit(static_cast<size_t>(nv), false);
    if (!ApplySymmetricSupport(b, &rows, &allowed, &refit)) break;
    for (int i = 0; i < nv; ++i) {
      if (refit[static_cast<size_t>(i)]) {
        rows[static_cast<size_t>(i)] = solve(i, allowed[static_cast<size_t>(i)]);
      }
    }
  }
  Eigen::MatrixXd mass(nv, nv * k);
  FitResult fit;
  fit.coefficients = Eigen::MatrixXd::Zero(nx, p);
  for (int i = 0; i < nv; ++i) {
    const RowFit& r = rows[static_cast<size_t>(i)];
    mass.row(i) = r.lhs;
    fit.coefficients.row(b.velocity(i)) = r.rhs;
    fit.iterations = std::max(fit.iterations, r.iterations);
  }
  // The kinematic rows, exact: ẋ = 1·w, (cos)' = −sin·w, (sin)' = cos·w.
  for (int i = 0; i < nv; ++i) {
    const Coordinate& c = b.mechanics().coordinates[static_cast<size_t>(i)];
    if (!c.angle) {
      fit.coefficients(c.index, b.force_index_velocity(0, i)) = 1.0;
    } else {
      fit.coefficients(c.angle->cos_index, b.force_index_velocity(b.trig_sin(i), i)) = -1.0;
      fit.coefficients(c.angle->sin_index, b.force_index_velocity(b.trig_cos(i), i)) = 1.0;
    }
  }
  return Publish(options, std::move(basis), std::move(mass), std::move(fit), x, u, y, {}, start);
}

}  // namespace

std::optional<std::string> MassMatrixGuard(const MassMatrixModel& model, int points, double ratio) {
  const auto [lo, hi] = model.DetRange(points);
  if (std::isfinite(lo) && std::isfinite(hi) && hi > 0 && lo >= ratio * hi) return std::nullopt;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "the fitted mass matrix is near singular: det M over a %d-point grid per angle "
                "ranges from %.3g to %.3g, and its smallest must be at least %g of its largest; "
                "the fit was refused and the previous model kept",
                points, lo, hi, ratio);
  return std::string(buf);
}

std::shared_ptr<const MassMatrixModel> FitMassMatrix(
    MassMatrixBasisPtr basis, const Eigen::MatrixXd& x, const Eigen::MatrixXd& u,
    const Eigen::MatrixXd& y, const Eigen::VectorXd& weights, const MassMatrixFitOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const MassMatrixBasis& b = *basis;  // Solve holds it
  const RowData data(b, x, u, y, weights);
  const RowSolver solve = [&](int i, const std::vector<bool>& allowed) {
    return FitRow(b, i, data, allowed, options);
  };
  return Solve(std::move(basis), solve, x, u, y, options, start);
}

int MassMatrixColumnCount(const MassMatrixBasis& basis) {
  return basis.nv() * basis.trig_size() + basis.force_size();
}

void MassMatrixColumns(const MassMatrixBasis& basis, const Eigen::MatrixXd& x,
                       const Eigen::MatrixXd& u, const Eigen::MatrixXd& y, Eigen::MatrixXd* theta,
                       Eigen::MatrixXd* targets) {
  const int nv = basis.nv(), k = basis.trig_size();
  Eigen::MatrixXd phi, psi;
  basis.trig().Evaluate(x, u, &phi);
  basis.force().Evaluate(x, u, &psi);
  theta->resize(x.rows(), MassMatrixColumnCount(basis));
  targets->resize(x.rows(), nv);
  for (int j = 0; j < nv; ++j) {
    const auto w = y.col(basis.velocity(j)).array();
    targets->col(j) = w.matrix();
    for (int t = 0; t < k; ++t) theta->col(j * k + t) = -(w * phi.col(t).array()).matrix();
  }
  theta->rightCols(psi.cols()) = psi;
}

std::shared_ptr<const MassMatrixModel> FitMassMatrixFromStats(
    MassMatrixBasisPtr basis, const GramStats& stats, double drift, const Eigen::MatrixXd& x,
    const Eigen::MatrixXd& u, const Eigen::MatrixXd& y, const Eigen::VectorXd& weights,
    const MassMatrixFitOptions& options, int* data_fits) {
  const auto start = std::chrono::steady_clock::now();
  const MassMatrixBasis& b = *basis;
  if (data_fits) *data_fits = 0;
  if (stats.features() != MassMatrixColumnCount(b) || stats.targets() != b.nv()) {
    throw Error(ErrorCode::kInternal, "FitMassMatrixFromStats: statistics of other columns");
  }
  // κ of each row's first regression: its later fits keep a subset of those columns, a
  // principal submatrix, whose scaled condition number is no larger (eigenvalue interlacing).
  std::vector<double> condition(static_cast<size_t>(b.nv()), NAN);
  std::optional<RowData> data;  // built only for a row the checks send to the data
  const RowSolver solve = [&](int i, const std::vector<bool>& allowed) {
    const std::vector<int> lhs = RowLhs(b, i, allowed);
    std::vector<Eigen::Index> cols(lhs.begin(), lhs.end());
    for (int m = 0; m < b.force_size(); ++m) cols.push_back(b.nv() * b.trig_size() + m);
    GramStats row;
    row.gram = stats.gram(cols, cols);
    row.cross = stats.cross(cols, Eigen::seqN(i, 1));
    row.yy = stats.yy.segment(i, 1);
    row.samples = stats.samples;
    // ls solves the normal equations on the data too, so the rule is the one to keep; STLSQ
    // takes the support condition, which its rows (κ ~10⁶ by design) need.
    const std::optional<FitResult> f =
        options.kind == ModelKind::kLs
            ? TryFitRidgeGram(row, options.ridge, drift)
            : TryFitStlsqGramSupport(row, options.stlsq, drift, &condition[static_cast<size_t>(i)]);
    if (f) return Unpack(b, lhs, *f);
    if (!data) data.emplace(b, x, u, y, weights);
    if (data_fits) ++*data_fits;
    return FitRow(b, i, *data, allowed, options);
  };
  return Solve(std::move(basis), solve, x, u, y, options, start);
}

std::shared_ptr<const MassMatrixModel> FitMassMatrixEnsemble(
    MassMatrixBasisPtr basis, const Eigen::MatrixXd& x, const Eigen::MatrixXd& u,
    const Eigen::MatrixXd& y, const Eigen::VectorXd& weights, const MassMatrixFitOptions& options,
    const std::vector<std::vector<int64_t>>& rows, EnsembleAggregate aggregate) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::shared_ptr<const MassMatrixModel>> members;
  std::vector<Eigen::MatrixXd> masses, xis;
  int iterations = 0;
  for (const std::vector<int64_t>& r : rows) {
    const Eigen::VectorXd w = weights.size() == x.rows() ? weights(r).eval() : Eigen::VectorXd();
    members.push_back(
        FitMassMatrix(basis, x(r, Eigen::all), u(r, Eigen::all), y(r, Eigen::all), w, options));
    masses.push_back(members.back()->mass_coefficients());
    xis.push_back(members.back()->coefficients());
    iterations = std::max(iterations, members.back()->fit().iterations);
  }
  Eigen::MatrixXd mass, stddev, inclusion;
  SummarizeMembers(masses, aggregate, &mass, &stddev, &inclusion);
  FitResult fit;
  SummarizeMembers(xis, aggregate, &fit.coefficients, &stddev, &inclusion);
  fit.iterations = iterations;
  return Publish(options, std::move(basis), std::move(mass), std::move(fit), x, u, y,
                 std::move(members), start);
}

}  // namespace sindyrl
