#pragma once
// model.kind nn: a feed-forward network trained on the refit window (model/nn_model.hpp).

#include <memory>

#include "learner/learner.hpp"
#include "model/nn_model.hpp"

namespace sindyrl {

class NnLearner final : public Learner {
 public:
  explicit NnLearner(const SessionConfig& config);

  bool has_model() const override { return true; }
  int64_t min_fit_samples() const override { return NnTrainer::kMinSamples; }
  void Admit(const ReplayBuffer&, std::span<const Transition>) override {}
  ModelSnapshot::Fitted Fit(const ReplayBuffer& buffer, const FitRequest& request) override;
  // Resumes the trainer from the current network (see NnTrainer::Resume: fresh Adam moments).
  void Restore(const ReplayBuffer& buffer, const ModelSnapshot* current) override;

 private:
  double dt_;
  NnTrainer trainer_;  // the mutable network and its Adam state
};

}  // namespace sindyrl
