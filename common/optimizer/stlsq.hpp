#pragma once
// Sparse regression with PySINDy's STLSQ semantics, and plain ridge least squares (LS).
//
// STLSQ (PySINDy 1.7/2.x BaseOptimizer.fit + STLSQ._reduce + SINDyOptimizer unbias):
//   1. x_n = x, or x / ‖column‖₂ when normalize_columns.
//   2. coef = lstsq(x_n, y) (minimum norm), support = all; history = [coef].
//   3. Up to max_iter times: if the whole support is empty, coef = 0 and stop. For each
//      target with a non-empty support: ridge (‖y − Xw‖² + α‖w‖², α not scaled by n) on the
//      supported columns; keep |w| ≥ threshold (over the full feature vector: unsupported
//      entries are 0). Append coef to history. Stop when the total support size equals the
//      initial one, or the nonzero pattern equals that of the previous history entry.
//   4. support = |coef| > 1e-14; when normalize_columns, coef ← coef / ‖column‖₂.
//   5. With unbias: for every target with a non-empty support, plain least squares of y on the
//      supported columns of the unnormalised x (minimum norm where rank-deficient).
// LS: ridge on all columns (α as given), no thresholding, no unbias.

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "core/error.hpp"

namespace sindyrl {

struct StlsqOptions {
  double threshold = 0.1;
  double alpha = 0.05;
  int max_iter = 20;
  bool normalize_columns = false;
  bool unbias = true;

  Issue Validate() const;  // the first field that is wrong ("threshold"), or nothing
};

struct RidgeOptions {
  double alpha = 1e-4;
  Issue Validate() const;
};

struct FitResult {
  Eigen::MatrixXd coefficients;  // n_targets × n_features (PySINDy's coefficients() layout)
  Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic> support;  // coefficients != 0
  int iterations = 0;    // ridge passes of the thresholding loop (0 for LS)
  Eigen::VectorXd rmse;  // per target, of theta * coefficientsᵀ against y
  int nonzero = 0;
  int samples = 0;
  double seconds = 0.0;  // wall time of the fit
};

// theta: n × p, y: n × targets. Requires n ≥ 1.
FitResult FitStlsq(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y,
                   const StlsqOptions& options);
FitResult FitRidge(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y,
                   const RidgeOptions& options);

// PySINDy's equations(precision): a term is dropped when rint(c·10^precision) == 0; the rest
// are "% .{precision}f name" joined by " + "; an empty row is " 0.000" (at precision 3).
std::string FormatEquation(const Eigen::RowVectorXd& coefficients,
                           const std::vector<std::string>& feature_names, int precision = 3);
// print(): "(name)' = " + FormatEquation(...), one per target; for a discrete-time model
// PySINDy writes "(name)[k+1] = " and its feature names carry [k] on every variable
// ("p[k] v[k]", "p[k]^2"; the constant stays "1"), which the caller passes.
enum class EquationForm { kContinuous, kDiscrete };
std::vector<std::string> FormatEquations(const Eigen::MatrixXd& coefficients,
                                         const std::vector<std::string>& feature_names,
                                         const std::vector<std::string>& target_names,
                                         int precision = 3,
                                         EquationForm form = EquationForm::kContinuous);

}  // namespace sindyrl
