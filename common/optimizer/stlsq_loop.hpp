#pragma once
// The thresholding loop of PySINDy's STLSQ (see stlsq.hpp), shared by the fit on the data
// (FitStlsq) and the fit from sufficient statistics (FitStlsqGram), so the support logic and
// the stop rule live in one place. Internal to common/optimizer.

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "optimizer/stlsq.hpp"

namespace sindyrl::stlsq_internal {

using BoolMatrix = Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic>;

// After the passes, a scaled weight above this is a term (PySINDy's 1e-14).
inline constexpr double kNonzeroWeight = 1e-14;

inline std::vector<Eigen::Index> SupportOf(const BoolMatrix& ind, Eigen::Index row) {
  std::vector<Eigen::Index> cols;
  for (Eigen::Index j = 0; j < ind.cols(); ++j) {
    if (ind(row, j)) cols.push_back(j);
  }
  return cols;
}

// coef: the dense least-squares start in scaled units (PySINDy's history[0]); reg: the column
// scales (ones without normalize_columns). ridge(i, cols) → ridge weights of target i on the
// supported scaled columns; lstsq(i, cols) → least squares of target i on the supported
// unscaled columns (the unbias step). Returns the coefficients in unscaled units.
template <typename Ridge, typename LeastSquares>
Eigen::MatrixXd ThresholdLoop(Eigen::MatrixXd coef, const Eigen::VectorXd& reg,
                              const StlsqOptions& options, const Ridge& ridge,
                              const LeastSquares& lstsq, int* iterations) {
  const Eigen::Index targets = coef.rows(), p = coef.cols();
  BoolMatrix ind = BoolMatrix::Constant(targets, p, true);
  const Eigen::Index initial_selected = ind.count();
  BoolMatrix previous_pattern = coef.array() != 0.0;

  for (int k = 0; k < options.max_iter; ++k) {
    if (ind.count() == 0) {
      coef.setZero();
      break;
    }
    coef.setZero();
    ++*iterations;
    for (Eigen::Index i = 0; i < targets; ++i) {
      const std::vector<Eigen::Index> cols = SupportOf(ind, i);
      if (cols.empty()) continue;
      const Eigen::VectorXd w = ridge(i, cols);
      for (size_t j = 0; j < cols.size(); ++j) coef(i, cols[j]) = w(static_cast<Eigen::Index>(j));
      for (Eigen::Index j = 0; j < p; ++j) {
        ind(i, j) = std::abs(coef(i, j)) >= options.threshold;
        if (!ind(i, j)) coef(i, j) = 0.0;
      }
    }
    const BoolMatrix pattern = coef.array() != 0.0;
    // PySINDy compares the support size with the initial one, not the previous iterate's.
    if (ind.count() == initial_selected || pattern == previous_pattern) break;
    previous_pattern = pattern;
  }

  ind = coef.array().abs() > kNonzeroWeight;
  coef = coef * reg.asDiagonal();
  if (options.unbias) {
    for (Eigen::Index i = 0; i < targets; ++i) {
      const std::vector<Eigen::Index> cols = SupportOf(ind, i);
      if (cols.empty()) continue;
      const Eigen::VectorXd w = lstsq(i, cols);
      for (size_t j = 0; j < cols.size(); ++j) coef(i, cols[j]) = w(static_cast<Eigen::Index>(j));
    }
  }
  return coef;
}

}  // namespace sindyrl::stlsq_internal
