#include "learner/mass_matrix_learner.hpp"

namespace sindyrl {

MassMatrixLearner::MassMatrixLearner(const SessionConfig& config)
    : config_(config),
      basis_(std::make_shared<const MassMatrixBasis>(config.model.mechanics, config.state_names,
                                                     config.action_names)),
      rows_(config.fit_rows(&basis_->force())) {}

ModelSnapshot::Fitted MassMatrixLearner::Fit(const ReplayBuffer& buffer,
                                             const FitRequest& request) {
  if (request.draws) {
    ThrowInvalid("ensemble applies to an ensemble's refit; this session has no model.ensemble");
  }
  const TransitionBatch data = buffer.Recent(request.window);
  Eigen::MatrixXd points, y;
  rows_.Points(data, &points, &y);
  Eigen::VectorXd weights;
  if (config_.refit.half_life) {
    const Eigen::Index n = points.rows();
    weights.resize(n);
    for (Eigen::Index i = 0; i < n; ++i) weights(i) = rows_.Weight(static_cast<double>(n - 1 - i));
  }
  MassMatrixFitOptions o;
  o.kind = config_.model.kind;
  o.stlsq = config_.model.stlsq;
  o.ridge = config_.model.ridge;
  return FitMassMatrix(basis_, points, data.u, y, weights, o);
}

}  // namespace sindyrl
