#include "learner/dqn_learner.hpp"

#include <cmath>

namespace sindyrl {
namespace {

DqnAgent BuildAgent(const SessionConfig& c) {
  try {
    return DqnAgent(c.state_dim(), c.Problem(), c.agent.dqn);
  } catch (const FieldError& e) {
    throw FieldError(e.issue().Under("agent"));
  }
}

}  // namespace

DqnLearner::DqnLearner(const SessionConfig& config) : agent_(BuildAgent(config)) {}

void DqnLearner::Check(std::span<const Transition> batch) const {
  for (size_t i = 0; i < batch.size(); ++i) {
    const std::string f = "transitions[" + std::to_string(i) + "]";
    if (!std::isfinite(batch[i].t)) ThrowInvalid(f + ".t must be a finite number");
    if (!std::isfinite(agent_.Reward(batch[i]))) ThrowInvalid(f + " gives a non-finite cost");
  }
}

void DqnLearner::Admit(const ReplayBuffer& /*buffer*/, std::span<const Transition> batch) {
  std::lock_guard lock(mu_);
  agent_.Observe(batch);
}

ModelSnapshot::Fitted DqnLearner::Fit(const ReplayBuffer&, const FitRequest&) {
  throw Error(ErrorCode::kInternal, "a dqn learner has no model to fit");
}

void DqnLearner::Restore(const ReplayBuffer& buffer, const ModelSnapshot* /*current*/) {
  std::lock_guard lock(mu_);
  for (int64_t i = 0; i < buffer.size(); ++i) agent_.Observe(buffer.At(i));
}

std::optional<ActResult> DqnLearner::Act(const Eigen::VectorXd& x, double t,
                                         const ActOptions& options) {
  std::lock_guard lock(mu_);
  DqnAction a = agent_.Act(x, t, options.greedy);
  ActResult r;
  r.u = std::move(a.u);
  r.source = std::move(a.source);
  return r;
}

DqnStats DqnLearner::stats() const {
  std::lock_guard lock(mu_);
  return agent_.stats();
}

}  // namespace sindyrl
