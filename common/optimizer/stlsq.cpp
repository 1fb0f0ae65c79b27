#include "optimizer/stlsq.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/error.hpp"
#include "optimizer/stlsq_loop.hpp"

namespace sindyrl {
namespace {

using Clock = std::chrono::steady_clock;

// Minimum-norm least squares (NumPy's lstsq / SciPy's gelsd give the same solution).
Eigen::MatrixXd LeastSquares(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  return x.completeOrthogonalDecomposition().solve(y);
}

// sklearn's ridge_regression with solver "auto" on dense data: Cholesky on the normal
// equations (primal when n_features <= n_samples, else the kernel form), falling back to the
// SVD solution when the system is not positive definite.
Eigen::VectorXd Ridge(const Eigen::MatrixXd& x, const Eigen::VectorXd& y, double alpha) {
  const Eigen::Index n = x.rows(), p = x.cols();
  if (p <= n) {
    Eigen::MatrixXd a = x.transpose() * x;
    a.diagonal().array() += alpha;
    Eigen::LLT<Eigen::MatrixXd> llt(a);
    if (llt.info() == Eigen::Success) return llt.solve(x.transpose() * y);
  } else {
    Eigen::MatrixXd k = x * x.transpose();
    k.diagonal().array() += alpha;
    Eigen::LLT<Eigen::MatrixXd> llt(k);
    if (llt.info() == Eigen::Success) return x.transpose() * llt.solve(y);
  }
  Eigen::BDCSVD<Eigen::MatrixXd> svd(x, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd s = svd.singularValues();
  Eigen::VectorXd d = Eigen::VectorXd::Zero(s.size());
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    if (s(i) > 1e-15) d(i) = s(i) / (s(i) * s(i) + alpha);
  }
  return svd.matrixV() * (d.asDiagonal() * (svd.matrixU().transpose() * y));
}

Eigen::MatrixXd Columns(const Eigen::MatrixXd& x, const std::vector<Eigen::Index>& cols) {
  Eigen::MatrixXd out(x.rows(), static_cast<Eigen::Index>(cols.size()));
  for (size_t j = 0; j < cols.size(); ++j) out.col(static_cast<Eigen::Index>(j)) = x.col(cols[j]);
  return out;
}

void Finish(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y, Clock::time_point start,
            FitResult* r) {
  r->support = r->coefficients.array() != 0.0;
  r->nonzero = static_cast<int>(r->support.count());
  r->samples = static_cast<int>(theta.rows());
  const Eigen::MatrixXd residual = theta * r->coefficients.transpose() - y;
  r->rmse = (residual.array().square().colwise().mean()).sqrt().transpose();
  r->seconds = std::chrono::duration<double>(Clock::now() - start).count();
}

void CheckShapes(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y) {
  if (theta.rows() < 1 || theta.rows() != y.rows() || theta.cols() < 1) {
    throw Error(ErrorCode::kInternal, "fit: theta and y must have the same, non-zero row count");
  }
}

}  // namespace

Issue StlsqOptions::Validate() const {
  if (!std::isfinite(threshold) || threshold < 0) {
    return FieldIssue{"threshold", "must be a finite number >= 0"};
  }
  if (!std::isfinite(alpha) || alpha < 0)
    return FieldIssue{"alpha", "must be a finite number >= 0"};
  if (max_iter < 1 || max_iter > 1000) return FieldIssue{"max_iter", IntegerRange(1, 1000)};
  return std::nullopt;
}

Issue RidgeOptions::Validate() const {
  if (!std::isfinite(alpha) || alpha < 0)
    return FieldIssue{"alpha", "must be a finite number >= 0"};
  return std::nullopt;
}

FitResult FitStlsq(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y,
                   const StlsqOptions& options) {
  const auto start = Clock::now();
  CheckShapes(theta, y);
  const Eigen::Index p = theta.cols();

  // Column scaling; a zero column keeps scale 1 (PySINDy would divide by zero).
  Eigen::VectorXd reg = Eigen::VectorXd::Ones(p);
  Eigen::MatrixXd xn = theta;
  if (options.normalize_columns) {
    for (Eigen::Index j = 0; j < p; ++j) {
      const double norm = theta.col(j).norm();
      if (norm > 0) reg(j) = 1.0 / norm;
    }
    xn = theta * reg.asDiagonal();
  }

  FitResult result;
  result.coefficients = stlsq_internal::ThresholdLoop(
      LeastSquares(xn, y).transpose(), reg, options,
      [&](Eigen::Index i, const std::vector<Eigen::Index>& cols) {
        return Ridge(Columns(xn, cols), y.col(i), options.alpha);
      },
      [&](Eigen::Index i, const std::vector<Eigen::Index>& cols) {
        return LeastSquares(Columns(theta, cols), y.col(i));
      },
      &result.iterations);
  Finish(theta, y, start, &result);
  return result;
}

FitResult FitRidge(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y,
                   const RidgeOptions& options) {
  const auto start = Clock::now();
  CheckShapes(theta, y);
  FitResult result;
  result.coefficients.resize(y.cols(), theta.cols());
  for (Eigen::Index i = 0; i < y.cols(); ++i) {
    result.coefficients.row(i) = Ridge(theta, y.col(i), options.alpha).transpose();
  }
  Finish(theta, y, start, &result);
  return result;
}

std::string FormatEquation(const Eigen::RowVectorXd& coefficients,
                           const std::vector<std::string>& feature_names, int precision) {
  const double scale = std::pow(10.0, precision);
  std::string eq;
  char buf[64];
  for (Eigen::Index j = 0; j < coefficients.size(); ++j) {
    const double c = coefficients(j);
    if (std::nearbyint(c * scale) == 0.0) continue;  // NumPy's round: half to even
    std::snprintf(buf, sizeof buf, "% .*f ", precision, c);
    if (!eq.empty()) eq += " + ";
    eq += buf;
    eq += feature_names[static_cast<size_t>(j)];
  }
  if (eq.empty()) {
    std::snprintf(buf, sizeof buf, "% .*f", precision, 0.0);
    eq = buf;
  }
  return eq;
}

std::vector<std::string> FormatEquations(const Eigen::MatrixXd& coefficients,
                                         const std::vector<std::string>& feature_names,
                                         const std::vector<std::string>& target_names,
                                         int precision, EquationForm form) {
  const char* lhs = form == EquationForm::kDiscrete ? ")[k+1] = " : ")' = ";
  std::vector<std::string> out;
  for (Eigen::Index i = 0; i < coefficients.rows(); ++i) {
    out.push_back("(" + target_names[static_cast<size_t>(i)] + lhs +
                  FormatEquation(coefficients.row(i), feature_names, precision));
  }
  return out;
}

}  // namespace sindyrl
