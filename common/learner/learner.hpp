#pragma once
// What a session learns from its transitions: one strategy per kind. A sparse regression
// (model.kind sindy, ls) and a neural network (nn) fit dynamics models that the session's
// planner plans with; a DQN (agent.kind dqn) learns a policy and chooses actions itself. The
// session keeps the replay buffer, the locks, the journal and the model history; a learner
// keeps whatever it fits with (a library and its running statistics, a network and its
// optimiser, a Q-network and its replay) and decides what a fit produces.
//
// Calls are serialised by the session's data lock, except Act, which may run beside them: a
// learner that acts keeps its own lock.
//
// A new kind is a new Learner (and an entry in MakeLearner); Session does not change.

#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "learner/model_snapshot.hpp"
#include "policy/policy_snapshot.hpp"
#include "replay/replay_buffer.hpp"
#include "session/compute_scheduler.hpp"
#include "session/session_config.hpp"

namespace sindyrl {

class FeatureLibrary;
class MassMatrixBasis;
struct DqnStats;

struct ActOptions {
  bool return_plan = false;
  bool explore = false;
  bool greedy = false;  // dqn: the greedy (evaluation) action; ignored by mbrl
};

struct ActResult {
  Eigen::VectorXd u;
  std::string source;  // "planner" | "exploration" | "policy" (dqn, dyna)
  int64_t model_version = 0;
  int64_t policy_version = 0;           // dyna's policy that acted (source policy); 0: none
  std::optional<double> expected_cost;  // planner only; nullopt when not finite
  Eigen::MatrixXd plan;                 // when return_plan and planned
  Eigen::MatrixXd states;               // and the planner is iLQR: x̄_0..x̄_H
  std::vector<Eigen::MatrixXd> gains;   // K_t, nu × nx each
};

// One fit: the buffer's most recent `window` transitions (0: all of them), the version the fit
// will publish (the seed of its random draws, e.g. an ensemble's), and, for an ensemble, the
// members' rows and features when the caller gives them (POST .../refit).
// What a learner seeds the session's next plan with (Learner::PlanGuide, Planner::Guide).
struct PlanGuidance {
  Eigen::MatrixXd actions;   // horizon × nu
  TerminalCostPtr terminal;  // or null
};

struct FitRequest {
  int64_t window = 0;
  int64_t version = 1;
  const EnsembleDraws* draws = nullptr;
};

// What a learner that works on its own (dyna's background training) may ask of its session.
// Session implements it; its methods may be called from the learner's own thread.
class LearnerHost {
 public:
  virtual ~LearnerHost() = default;
  // A slot of the daemon's compute scheduler for one piece of the learner's work.
  virtual ComputeScheduler::Turn Compute() const = 0;
  // A policy the learner has just made current: journaled and announced. A journal that
  // refuses it throws; the learner keeps serving the policy (memory is ahead of the disk
  // until the next one is stored).
  virtual void PolicyPublished(const PolicyPtr& policy) = 0;
};

class Learner {
 public:
  virtual ~Learner() = default;

  // Set by the session before it is shared; the host outlives the learner's work (Stop).
  virtual void Attach(LearnerHost* host) { (void)host; }
  // Stops and waits for whatever the learner runs on its own thread; called before the session
  // goes away. After it the learner publishes nothing.
  virtual void Stop() {}
  // Waits until the learner's own work queued so far is done (nothing to wait for by default).
  virtual void WaitIdle() {}

  // Whether this learner fits a dynamics model (refit, model and predict apply). When not,
  // why not, as the start of a sentence ("this session's agent.kind is dqn, which ...").
  virtual bool has_model() const = 0;
  virtual std::string no_model_reason() const { return ""; }
  // The fewest transitions a fit window needs, and what that count is (" (one per library
  // feature)"), for the not-ready message.
  virtual int64_t min_fit_samples() const = 0;
  virtual std::string min_fit_note() const { return ""; }

  // Refuses a batch it could not learn from (Error(kInvalidArgument) naming
  // "transitions[i]"), before anything is journaled or stored. Times are filled in.
  virtual void Check(std::span<const Transition> batch) const { (void)batch; }
  // Around the buffer's push of a batch: `incoming` transitions are about to enter the
  // buffer (some may push older ones out); then they have.
  virtual void Retire(const ReplayBuffer& buffer, int64_t incoming) {
    (void)buffer, (void)incoming;
  }
  virtual void Admit(const ReplayBuffer& buffer, std::span<const Transition> batch) = 0;

  // A fit whose window holds at least min_fit_samples() transitions. Only when has_model().
  // Error(kInvalidArgument) when request.draws do not fit this learner (none has them but an
  // ensemble's).
  virtual ModelSnapshot::Fitted Fit(const ReplayBuffer& buffer, const FitRequest& request) = 0;

  // After the buffer was restored (Session::Restore): rebuilds what the learner keeps from the
  // stored transitions and the current model (null before the first fit).
  virtual void Restore(const ReplayBuffer& buffer, const ModelSnapshot* current) = 0;

  // After the session published `model` (under its data lock, the buffer as the fit saw it):
  // a learner that learns from models (dyna) starts its work here.
  virtual void Published(const ReplayBuffer& buffer, const SnapshotPtr& model) {
    (void)buffer, (void)model;
  }
  // A stored policy, after Restore: served as it was.
  virtual void RestorePolicy(const PolicyPtr& policy) { (void)policy; }

  // A learner that chooses actions itself (dqn, dyna's policy) answers here; the others return
  // nothing and the session plans with the current model.
  virtual std::optional<ActResult> Act(const Eigen::VectorXd& x, double t,
                                       const ActOptions& options) {
    (void)x, (void)t, (void)options;
    return std::nullopt;
  }
  // When the session plans: the actions (horizon × nu) its planner should start from instead
  // of its own warm start and a terminal cost for that plan (dyna's guided act: the policy's
  // rollout in `model`, the value network's −V), or nothing (Planner::Guide).
  virtual std::optional<PlanGuidance> PlanGuide(const DynamicsModel& model,
                                                const ControlProblem& problem,
                                                const Eigen::VectorXd& x, double t,
                                                int horizon) const {
    (void)model, (void)problem, (void)x, (void)t, (void)horizon;
    return std::nullopt;
  }
  // The newest trained policy (dyna), null before the first or for a learner without one.
  virtual PolicyPtr policy() const { return nullptr; }

  // What the server reports and stores of a learner, asked of the learner itself so that
  // nothing outside common/learner/ needs its kind: the feature library an explicit sparse
  // model is over, the basis a mass-matrix model is over, an agent's training state (false
  // when it has none). Null or false where the learner has no such thing.
  virtual const FeatureLibrary* library() const { return nullptr; }
  virtual std::shared_ptr<const MassMatrixBasis> mass_matrix_basis() const { return nullptr; }
  virtual bool AgentStats(DqnStats* out) const {
    (void)out;
    return false;
  }
};

// The learner of a valid configuration: by agent.kind, then model.kind. Throws FieldError
// (e.g. "model.library.terms[2] ...") for what only building it can find.
std::unique_ptr<Learner> MakeLearner(const SessionConfig& config);

}  // namespace sindyrl
