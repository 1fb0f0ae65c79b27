#pragma once
// agent.kind "dyna": a model learner (any model kind) plus a policy trained in its newest model
// after each publish (Sutton's Dyna; sindy-rl's dyna.py trains PPO in an E-SINDy model so).
// Everything about the model is the wrapped learner's; this one adds the training, the
// distilled sparse policy and acting with them.
//
// Training after a publish runs `steps_per_fit` surrogate steps, one trainer iteration per turn
// of the daemon's compute scheduler, so it takes its share like a plan and never holds a
// session lock that act needs. train "sync" runs it in the publishing call; "background" on a
// thread of its own, which takes the newest published model when it is free (a model that
// arrives while one trains waits; an older waiting one is dropped).

#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "learner/learner.hpp"
#include "policy/dyna_options.hpp"
#include "policy/policy.hpp"

namespace sindyrl {

class DynaLearner final : public Learner {
 public:
  DynaLearner(const SessionConfig& config, std::unique_ptr<Learner> model_learner);
  ~DynaLearner() override;

  void Attach(LearnerHost* host) override { host_ = host; }
  void Stop() override;

  bool has_model() const override { return true; }
  int64_t min_fit_samples() const override { return model_->min_fit_samples(); }
  std::string min_fit_note() const override { return model_->min_fit_note(); }
  void Check(std::span<const Transition> batch) const override { model_->Check(batch); }
  void Retire(const ReplayBuffer& buffer, int64_t incoming) override {
    model_->Retire(buffer, incoming);
  }
  void Admit(const ReplayBuffer& buffer, std::span<const Transition> batch) override {
    model_->Admit(buffer, batch);
  }
  ModelSnapshot::Fitted Fit(const ReplayBuffer& buffer, const FitRequest& request) override {
    return model_->Fit(buffer, request);
  }
  void Restore(const ReplayBuffer& buffer, const ModelSnapshot* current) override {
    model_->Restore(buffer, current);
  }
  const FeatureLibrary* library() const override { return model_->library(); }
  std::shared_ptr<const MassMatrixBasis> mass_matrix_basis() const override {
    return model_->mass_matrix_basis();
  }

  void Published(const ReplayBuffer& buffer, const SnapshotPtr& model) override;
  void RestorePolicy(const PolicyPtr& policy) override;
  std::optional<ActResult> Act(const Eigen::VectorXd& x, double t,
                               const ActOptions& options) override;
  std::optional<PlanGuidance> PlanGuide(const DynamicsModel& model, const ControlProblem& problem,
                                        const Eigen::VectorXd& x, double t,
                                        int horizon) const override;
  PolicyPtr policy() const override;

  // Until no training is queued or running.
  void WaitIdle() override;

 private:
  struct Job {
    SnapshotPtr model;
    Eigen::MatrixXd starts;
  };
  // Trains on job's model and publishes the result; requires train_mu_.
  void TrainLocked(const Job& job);
  void Run();  // the background thread

  const SessionConfig& config_;
  const DynaOptions& options_;
  const ControlProblem problem_;
  std::unique_ptr<Learner> model_;
  PolicyTrainerOptions trainer_options_;  // options_.trainer with the planner's integrator
  LearnerHost* host_ = nullptr;

  std::mutex train_mu_;  // trainer_, rng_ (one training at a time)
  std::unique_ptr<PolicyTrainer> trainer_;
  Rng rng_;

  mutable std::mutex policy_mu_;  // published_ (held only to copy or swap the pointer)
  PolicyPtr published_;

  std::mutex queue_mu_;  // pending_, busy_, stop_
  std::condition_variable queue_cv_;
  std::optional<Job> pending_;
  bool busy_ = false;
  bool stop_ = false;
  std::thread worker_;  // background only
};

}  // namespace sindyrl
