#include "replay/fit_rows.hpp"

#include <cmath>

namespace sindyrl {

const char* DerivativeTargetName(DerivativeTarget target) {
  switch (target) {
    case DerivativeTarget::kForward:
      return "forward";
    case DerivativeTarget::kMidpoint:
      return "midpoint";
    case DerivativeTarget::kDiscrete:
      return "discrete";
  }
  return "forward";
}

std::optional<DerivativeTarget> ParseDerivativeTarget(std::string_view name) {
  for (DerivativeTarget t :
       {DerivativeTarget::kForward, DerivativeTarget::kMidpoint, DerivativeTarget::kDiscrete}) {
    if (name == DerivativeTargetName(t)) return t;
  }
  return std::nullopt;
}

void FitRows::Build(const TransitionBatch& batch, Eigen::MatrixXd* theta,
                    Eigen::MatrixXd* y) const {
  switch (target) {
    case DerivativeTarget::kForward:
      library->Evaluate(batch.x, batch.u, theta);
      *y = (batch.x_next - batch.x) / dt;
      return;
    case DerivativeTarget::kMidpoint: {
      Eigen::MatrixXd mid = 0.5 * (batch.x + batch.x_next);
      // On the circle: the chord's midpoint has norm cos(Δθ/2) < 1, off the manifold the
      // library's identities (cos² + sin² = 1) and the rollouts' projection assume.
      for (const AnglePair& a : angles) {
        for (Eigen::Index i = 0; i < mid.rows(); ++i) {
          const double r = std::hypot(mid(i, a.cos_index), mid(i, a.sin_index));
          if (r > 0) {
            mid(i, a.cos_index) /= r;
            mid(i, a.sin_index) /= r;
          }
        }
      }
      library->Evaluate(mid, batch.u, theta);
      *y = (batch.x_next - batch.x) / dt;
      return;
    }
    case DerivativeTarget::kDiscrete:
      library->Evaluate(batch.x, batch.u, theta);
      *y = batch.x_next;
      return;
  }
}

double FitRows::Weight(double age) const { return half_life ? std::exp2(-age / *half_life) : 1.0; }

void FitRows::BuildWeighted(const TransitionBatch& window, Eigen::MatrixXd* theta,
                            Eigen::MatrixXd* y, Eigen::VectorXd* weights) const {
  Build(window, theta, y);
  const Eigen::Index n = theta->rows();
  if (weights) weights->setOnes(n);
  if (!half_life) return;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double w = Weight(static_cast<double>(n - 1 - i));
    const double s = std::sqrt(w);
    theta->row(i) *= s;
    y->row(i) *= s;
    if (weights) (*weights)(i) = w;
  }
}

}  // namespace sindyrl
