#pragma once
// STLSQ and ridge from sufficient statistics (ΘᵀΘ, ΘᵀY, Σy², n) instead of the data: a fit
// costs a p × p solve per ridge pass, however many rows the window has. Same semantics as
// FitStlsq / FitRidge (optimizer/stlsq.hpp): the same initial least squares, ridge passes,
// support rule, stop rule and unbias, each solved through the normal equations.
//
// The normal equations square the condition number, so this path is only taken when it
// agrees with the exact one (QR/COD on the window). The rule: with Ĝ = D^-½·G·D^-½ the
// Gram matrix scaled to a unit diagonal (Cholesky's error depends on the scaled condition
// number, not on column scales), take the Gram path only when
//     n ≥ p  and  κ₂(Ĝ) · drift ≤ kMaxGramCondition (1e6),
// where drift ≥ 1 bounds how much the statistics' rounding error exceeds that of a fresh
// build (replay/window_stats.hpp). A solve's relative error is then about κ·ε ≈ 1e-10, so both
// paths agree to ~1e-9 on the coefficients and make the same thresholding decisions except
// for terms within that distance of the threshold. A singular Gram (e.g. a degree-2 library
// on unit-circle data, where 1 = cos² + sin²) has κ = ∞ and always takes the exact path.
//
// STLSQ has a weaker condition (TryFitStlsqGramSupport) for libraries whose Gram matrix is
// ill-conditioned by design, as a mass-matrix row's (κ ~10⁶: det M and adj(M)·r lie in its
// libraries). FitStlsq's ridge passes solve the normal equations too (Cholesky, as sklearn),
// so there the two paths differ only by the statistics' rounding: their weights agree to
// about κ₂(Â)·drift·ε·‖w‖, Â the unit-diagonal scaling of all columns' ridge matrix (a pass
// solves a principal submatrix, no worse conditioned). The initial least squares only seeds
// the support's pattern, and the unbias solves the final support alone. So the fits agree
// when κ₂(Â)·drift ≤ kMaxSupportCondition (1e10), every decision of every pass (|w| against
// the threshold, then against 1e-14) is more than kDecisionMargin (1e-13, ~1000 ε) ·
// κ₂(Â)·drift·‖w‖ from its boundary, the initial solution has no zero, and the final
// support's Gram matrix passes the rule above (without the unbias: the last pass's ridge
// matrix, whose solution is then the result). The fit checks these as it goes.
//
// rmse comes from the statistics, rss = Σy² − 2·cᵀΘᵀy + cᵀΘᵀΘc (clamped at 0): its absolute
// error is about ε·Σy², i.e. rmse is exact to ~1e-8 of the rms of y, not relative to itself.

#include <Eigen/Dense>
#include <cstdint>
#include <optional>

#include "optimizer/stlsq.hpp"

namespace sindyrl {

inline constexpr double kMaxGramCondition = 1e6;
inline constexpr double kMaxSupportCondition = 1e10;
inline constexpr double kDecisionMargin = 1e-13;

struct GramStats {
  Eigen::MatrixXd gram;   // p × p, ΘᵀΘ (both triangles)
  Eigen::MatrixXd cross;  // p × targets, ΘᵀY
  Eigen::VectorXd yy;     // targets, Σ over rows of y²
  int64_t samples = 0;

  int features() const { return static_cast<int>(gram.rows()); }
  int targets() const { return static_cast<int>(cross.cols()); }
  static GramStats FromData(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y);
};

// κ₂ of the unit-diagonal scaling of gram + ridge·I; +∞ when singular, a diagonal entry is
// not positive, or anything is non-finite.
double ScaledCondition(const Eigen::MatrixXd& gram, double ridge = 0.0);

// Whether the rule above allows the Gram path for these statistics (ridge: the α that is
// added to the diagonal, 0 for STLSQ, whose unbias and initial solves use none).
bool GramPathApplies(const GramStats& stats, double ridge, double drift);

// The fits on the statistics. They do not check the rule (callers use the Try* forms or
// GramPathApplies); each needs samples ≥ 1. FitResult::seconds is the solve's wall time.
FitResult FitStlsqGram(const GramStats& stats, const StlsqOptions& options);
FitResult FitRidgeGram(const GramStats& stats, const RidgeOptions& options);

// nullopt when the rule sends the fit to the exact path.
std::optional<FitResult> TryFitStlsqGram(const GramStats& stats, const StlsqOptions& options,
                                         double drift = 1.0);
std::optional<FitResult> TryFitRidgeGram(const GramStats& stats, const RidgeOptions& options,
                                         double drift = 1.0);

// STLSQ under the weaker condition above; nullopt when a check fails. condition: κ₂(Â), read
// when finite (a bound the caller has, e.g. a superset of these columns' by interlacing), else
// computed and written back; null: computed.
std::optional<FitResult> TryFitStlsqGramSupport(const GramStats& stats, const StlsqOptions& options,
                                                double drift = 1.0, double* condition = nullptr);

}  // namespace sindyrl
