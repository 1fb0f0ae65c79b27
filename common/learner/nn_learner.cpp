#include "learner/nn_learner.hpp"

namespace sindyrl {
namespace {

NnTrainer BuildTrainer(const SessionConfig& c) {
  try {
    return NnTrainer(c.state_dim(), c.action_dim(), c.model.nn);
  } catch (const FieldError& e) {
    throw FieldError(e.issue().Under("model.nn"));
  }
}

}  // namespace

NnLearner::NnLearner(const SessionConfig& config)
    : dt_(config.dt), trainer_(BuildTrainer(config)) {}

ModelSnapshot::Fitted NnLearner::Fit(const ReplayBuffer& buffer, const FitRequest& request) {
  if (request.draws) ThrowInvalid("ensemble applies to an ensemble's refit; this model has none");
  return trainer_.Fit(buffer.Recent(request.window), dt_);
}

void NnLearner::Restore(const ReplayBuffer& /*buffer*/, const ModelSnapshot* current) {
  if (current && current->nn()) trainer_.Resume(*current->nn());
}

}  // namespace sindyrl
