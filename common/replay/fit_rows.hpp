#pragma once
// The rows a sparse fit regresses: Θ of some point of each transition against a target, and
// the rows' weights. One definition for the fit on the window's data and for the running
// statistics (window_stats.hpp), so both fit the same problem.
//
// Derivative targets (model.derivative):
//   forward   Θ(x, u)  against (x_next − x)/dt: first order; the study's, and the v1 default
//   midpoint  Θ(m, u)  against (x_next − x)/dt, m = (x + x_next)/2 (for an angle pair, the
//             average (c, s) divided by its norm): second order, the same data
//   discrete  Θ(x, u)  against x_next: PySINDy's discrete-time SINDy; the model is a map
//
// Forgetting (refit.half_life h): the row of age a (0 for the newest) weighs 2^(−a/h); a
// weighted least squares is the plain one on rows scaled by √w, so the fits take Θ and the
// targets already scaled.

#include <Eigen/Dense>
#include <optional>
#include <string_view>
#include <vector>

#include "core/angle_pair.hpp"
#include "library/feature_library.hpp"
#include "replay/replay_buffer.hpp"

namespace sindyrl {

enum class DerivativeTarget { kForward, kMidpoint, kDiscrete };
const char* DerivativeTargetName(DerivativeTarget target);  // "forward", "midpoint", "discrete"
std::optional<DerivativeTarget> ParseDerivativeTarget(std::string_view name);

struct FitRows {
  const FeatureLibrary* library = nullptr;  // outlives this
  DerivativeTarget target = DerivativeTarget::kForward;
  double dt = 0.05;
  std::vector<AnglePair> angles;    // for the midpoint on the circle
  std::optional<double> half_life;  // in transitions; none: every row weighs 1

  // The points the library is evaluated at (n × nx: x, or the midpoint) and the targets
  // (n × nx) of a batch, unweighted.
  void Points(const TransitionBatch& batch, Eigen::MatrixXd* points, Eigen::MatrixXd* y) const;
  // Θ (n × p) and the targets (n × nx) of a batch, unweighted.
  void Build(const TransitionBatch& batch, Eigen::MatrixXd* theta, Eigen::MatrixXd* y) const;
  // The weight of a row of age `age` (1 without forgetting).
  double Weight(double age) const;
  // Θ and targets of the most recent rows of a window, each scaled by √w of its age (the
  // newest row last, age 0); the weights in `weights` when not null.
  void BuildWeighted(const TransitionBatch& window, Eigen::MatrixXd* theta, Eigen::MatrixXd* y,
                     Eigen::VectorXd* weights = nullptr) const;
  // BuildWeighted's scaling on rows built some other way (the last row the newest).
  void Weigh(Eigen::MatrixXd* theta, Eigen::MatrixXd* y, Eigen::VectorXd* weights = nullptr) const;
};

}  // namespace sindyrl
