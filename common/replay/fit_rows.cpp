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

void FitRows::Points(const TransitionBatch& batch, Eigen::MatrixXd* points,
                     Eigen::MatrixXd* y) const {
  *points = batch.x;
  *y = target == DerivativeTarget::kDiscrete ? batch.x_next : (batch.x_next - batch.x) / dt;
  if (target != DerivativeTarget::kMidpoint) return;
  *points = 0.5 * (batch.x + batch.x_next);
  // On the circle: the chord's midpoint has norm cos(Δθ/2) < 1, off the manifold the
  // library's identities (cos² + sin² = 1) and the rollouts' projection assume.
  for (const AnglePair& a : angles) {
    for (Eigen::Index i = 0; i < points->rows(); ++i) {
      const double r = std::hypot((*points)(i, a.cos_index), (*points)(i, a.sin_index));
      if (r > 0) {
        (*points)(i, a.cos_index) /= r;
        (*points)(i, a.sin_index) /= r;
      }
    }
  }
}

void FitRows::Build(const TransitionBatch& batch, Eigen::MatrixXd* theta,
                    Eigen::MatrixXd* y) const {
  if (target == DerivativeTarget::kMidpoint) {
    Eigen::MatrixXd mid;
    Points(batch, &mid, y);
    library->Evaluate(mid, batch.u, theta);
    return;
  }
  // Forward and discrete evaluate at x itself, without a copy.
  library->Evaluate(batch.x, batch.u, theta);
  *y = target == DerivativeTarget::kDiscrete ? batch.x_next : (batch.x_next - batch.x) / dt;
}

double FitRows::Weight(double age) const { return half_life ? std::exp2(-age / *half_life) : 1.0; }

void FitRows::BuildWeighted(const TransitionBatch& window, Eigen::MatrixXd* theta,
                            Eigen::MatrixXd* y, Eigen::VectorXd* weights) const {
  Build(window, theta, y);
  Weigh(theta, y, weights);
}

void FitRows::Weigh(Eigen::MatrixXd* theta, Eigen::MatrixXd* y, Eigen::VectorXd* weights) const {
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
