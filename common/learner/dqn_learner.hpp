#pragma once
// agent.kind dqn: the model-free baseline (agent/dqn.hpp). It learns a policy from every
// transition as it is stored and chooses actions itself; it fits no dynamics model.

#include <mutex>

#include "agent/dqn.hpp"
#include "learner/learner.hpp"

namespace sindyrl {

class DqnLearner final : public Learner {
 public:
  explicit DqnLearner(const SessionConfig& config);

  bool has_model() const override { return false; }
  std::string no_model_reason() const override {
    return "this session's agent.kind is dqn, which learns no dynamics model";
  }
  int64_t min_fit_samples() const override { return 0; }
  // What the agent would refuse is refused before it is journaled: a restore replays the
  // journal into a fresh agent, which must accept all of it.
  void Check(std::span<const Transition> batch) const override;
  void Admit(const ReplayBuffer& buffer, std::span<const Transition> batch) override;
  ModelSnapshot::Fitted Fit(const ReplayBuffer& buffer, const FitRequest& request) override;
  // Observe is deterministic given the transitions (its minibatch draws have their own
  // stream), so the networks come back as they were while the buffer still holds every
  // transition ever stored.
  void Restore(const ReplayBuffer& buffer, const ModelSnapshot* current) override;
  std::optional<ActResult> Act(const Eigen::VectorXd& x, double t,
                               const ActOptions& options) override;

  DqnStats stats() const;
  bool AgentStats(DqnStats* out) const override {
    *out = stats();
    return true;
  }

 private:
  mutable std::mutex mu_;  // agent_: Admit and Act may run at once
  DqnAgent agent_;
};

}  // namespace sindyrl
