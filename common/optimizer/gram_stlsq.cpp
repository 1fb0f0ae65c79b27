#include "optimizer/gram_stlsq.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "core/error.hpp"
#include "optimizer/stlsq_loop.hpp"

namespace sindyrl {
namespace {

using Clock = std::chrono::steady_clock;
using Index = Eigen::Index;

// Solves the normal equations a·w = b (a = XᵀX [+ αI]) by Cholesky, as sklearn's ridge and,
// for full-rank X, lstsq do. A singular a (only when the rule was not checked) gets the
// minimum-norm solution a⁺b, which is also the minimum-norm least-squares one.
Eigen::MatrixXd SolveNormal(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  Eigen::LLT<Eigen::MatrixXd> llt(a);
  if (llt.info() == Eigen::Success) return llt.solve(b);
  return a.completeOrthogonalDecomposition().solve(b);
}

// The normal equations of the columns `cols` only, plus alpha on the diagonal.
Eigen::VectorXd SolveOn(const Eigen::MatrixXd& gram, const Eigen::MatrixXd& cross, Index target,
                        const std::vector<Index>& cols, double alpha) {
  Eigen::MatrixXd a = gram(cols, cols);
  a.diagonal().array() += alpha;
  return SolveNormal(a, cross(cols, target));
}

void CheckStats(const GramStats& s) {
  const Index p = s.gram.rows();
  if (p < 1 || s.gram.cols() != p || s.cross.rows() != p || s.cross.cols() < 1 ||
      s.yy.size() != s.cross.cols() || s.samples < 1) {
    throw Error(ErrorCode::kInternal, "Gram fit: inconsistent statistics or no samples");
  }
}

// Support, counts and rmse from the statistics: rss = Σy² − 2·cᵀΘᵀy + cᵀΘᵀΘc.
void Finish(const GramStats& s, Clock::time_point start, FitResult* r) {
  r->support = r->coefficients.array() != 0.0;
  r->nonzero = static_cast<int>(r->support.count());
  r->samples = static_cast<int>(s.samples);
  r->rmse.resize(s.targets());
  for (Index i = 0; i < s.targets(); ++i) {
    const Eigen::VectorXd c = r->coefficients.row(i).transpose();
    const double rss = s.yy(i) - 2.0 * c.dot(s.cross.col(i)) + c.dot(s.gram * c);
    r->rmse(i) = std::sqrt(std::max(rss, 0.0) / static_cast<double>(s.samples));
  }
  r->seconds = std::chrono::duration<double>(Clock::now() - start).count();
}

// Whether every decision STLSQ takes on ridge weights w (kept: |w| ≥ threshold; then
// nonzero: |w| > kNonzeroWeight) is more than tolerance·‖w‖ from its boundary.
bool Decided(const Eigen::VectorXd& w, double threshold, double tolerance) {
  const double d = tolerance * w.norm();
  for (Index j = 0; j < w.size(); ++j) {
    const double a = std::abs(w(j));
    if (std::abs(a - threshold) <= d) return false;
    if (a >= threshold && a - stlsq_internal::kNonzeroWeight <= d) return false;
  }
  return true;
}

// The column scales and the scaled statistics of FitStlsq's normalize_columns.
struct Scaled {
  Scaled(const GramStats& s, bool normalize) : reg(Eigen::VectorXd::Ones(s.features())) {
    // ‖column j‖ = √G_jj; a zero column keeps scale 1, as in FitStlsq.
    if (normalize) {
      for (Index j = 0; j < reg.size(); ++j) {
        if (s.gram(j, j) > 0) reg(j) = 1.0 / std::sqrt(s.gram(j, j));
      }
    }
    gram = reg.asDiagonal() * s.gram * reg.asDiagonal();
    cross = reg.asDiagonal() * s.cross;
  }
  Eigen::VectorXd reg;
  Eigen::MatrixXd gram, cross;
};

}  // namespace

GramStats GramStats::FromData(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y) {
  if (theta.rows() != y.rows()) {
    throw Error(ErrorCode::kInternal, "GramStats: theta and y must have the same row count");
  }
  GramStats s;
  s.gram.setZero(theta.cols(), theta.cols());
  s.gram.selfadjointView<Eigen::Lower>().rankUpdate(theta.transpose());
  s.gram.triangularView<Eigen::StrictlyUpper>() = s.gram.transpose();
  s.cross.noalias() = theta.transpose() * y;
  s.yy = y.colwise().squaredNorm().transpose();
  s.samples = theta.rows();
  return s;
}

double ScaledCondition(const Eigen::MatrixXd& gram, double ridge) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const Index p = gram.rows();
  if (p < 1 || gram.cols() != p || !gram.allFinite()) return kInf;
  Eigen::VectorXd d = gram.diagonal().array() + ridge;
  if (!(d.array() > 0.0).all()) return kInf;
  d = d.array().rsqrt();
  Eigen::MatrixXd scaled = d.asDiagonal() * gram * d.asDiagonal();
  scaled.diagonal().array() += ridge * d.array().square();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(scaled, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success) return kInf;
  const double lo = eig.eigenvalues().minCoeff(), hi = eig.eigenvalues().maxCoeff();
  return lo > 0.0 ? hi / lo : kInf;
}

bool GramPathApplies(const GramStats& stats, double ridge, double drift) {
  if (stats.samples < stats.features() || stats.features() < 1) return false;
  if (!(drift >= 1.0) || !std::isfinite(drift)) return false;
  return ScaledCondition(stats.gram, ridge) * drift <= kMaxGramCondition;
}

FitResult FitStlsqGram(const GramStats& s, const StlsqOptions& options) {
  const auto start = Clock::now();
  CheckStats(s);
  const Scaled n(s, options.normalize_columns);

  // FitStlsq's thresholding loop, with the normal equations in place of the data.
  FitResult result;
  result.coefficients = stlsq_internal::ThresholdLoop(
      SolveNormal(n.gram, n.cross).transpose(), n.reg, options,
      [&](Index i, const std::vector<Index>& cols) {
        return SolveOn(n.gram, n.cross, i, cols, options.alpha);
      },
      [&](Index i, const std::vector<Index>& cols) {
        return SolveOn(s.gram, s.cross, i, cols, 0.0);
      },
      &result.iterations);
  Finish(s, start, &result);
  return result;
}

FitResult FitRidgeGram(const GramStats& s, const RidgeOptions& options) {
  const auto start = Clock::now();
  CheckStats(s);
  Eigen::MatrixXd a = s.gram;
  a.diagonal().array() += options.alpha;
  FitResult result;
  result.coefficients.resize(s.targets(), s.features());
  for (Index i = 0; i < s.targets(); ++i) {
    result.coefficients.row(i) = SolveNormal(a, s.cross.col(i)).transpose();
  }
  Finish(s, start, &result);
  return result;
}

std::optional<FitResult> TryFitStlsqGram(const GramStats& stats, const StlsqOptions& options,
                                         double drift) {
  if (!GramPathApplies(stats, 0.0, drift)) return std::nullopt;
  return FitStlsqGram(stats, options);
}

std::optional<FitResult> TryFitRidgeGram(const GramStats& stats, const RidgeOptions& options,
                                         double drift) {
  if (!GramPathApplies(stats, options.alpha, drift)) return std::nullopt;
  return FitRidgeGram(stats, options);
}

std::optional<FitResult> TryFitStlsqGramSupport(const GramStats& s, const StlsqOptions& options,
                                                double drift, double* condition) {
  const auto start = Clock::now();
  CheckStats(s);
  if (s.samples < s.features() || !(drift >= 1.0) || !std::isfinite(drift)) return std::nullopt;
  const Scaled n(s, options.normalize_columns);
  double kappa = condition ? *condition : NAN;
  if (!std::isfinite(kappa)) kappa = ScaledCondition(n.gram, options.alpha);
  if (condition) *condition = kappa;
  if (!(kappa * drift <= kMaxSupportCondition)) return std::nullopt;
  const double tolerance = kDecisionMargin * kappa * drift;

  const Eigen::MatrixXd initial = SolveNormal(n.gram, n.cross).transpose();
  bool certain = (initial.array() != 0.0).all();
  FitResult result;
  result.coefficients = stlsq_internal::ThresholdLoop(
      initial, n.reg, options,
      [&](Index i, const std::vector<Index>& cols) {
        Eigen::VectorXd w = SolveOn(n.gram, n.cross, i, cols, options.alpha);
        certain = certain && Decided(w, options.threshold, tolerance);
        return w;
      },
      [&](Index i, const std::vector<Index>& cols) {
        certain = certain && ScaledCondition(s.gram(cols, cols)) * drift <= kMaxGramCondition;
        return SolveOn(s.gram, s.cross, i, cols, 0.0);
      },
      &result.iterations);
  // Without the unbias the last ridge pass is the result: the rule for its matrix.
  for (Index i = 0; certain && !options.unbias && i < s.targets(); ++i) {
    std::vector<Index> cols;
    for (Index j = 0; j < s.features(); ++j) {
      if (result.coefficients(i, j) != 0.0) cols.push_back(j);
    }
    certain = cols.empty() ||
              ScaledCondition(n.gram(cols, cols), options.alpha) * drift <= kMaxGramCondition;
  }
  if (!certain) return std::nullopt;
  Finish(s, start, &result);
  return result;
}

}  // namespace sindyrl
