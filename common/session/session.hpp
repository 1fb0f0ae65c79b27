#pragma once
// A session: one controller's replay buffer, its current model and model history, its
// planner, its cost. The server maps HTTP/JSON onto these methods; nothing here knows HTTP.
//
// Concurrency: transitions and refits of one session are serialised by the session; `act`
// takes the current immutable model (a shared_ptr copy) and plans without blocking a refit,
// which swaps in a new model when done. Sessions are independent of each other.

#include <Eigen/Dense>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "agent/dqn.hpp"
#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "model/nn_model.hpp"
#include "model/sparse_model.hpp"
#include "optimizer/stlsq.hpp"
#include "planner/planner.hpp"
#include "replay/replay_buffer.hpp"
#include "replay/window_stats.hpp"

namespace sindyrl {

struct ModelOptions {
  std::string kind = "sindy";  // "sindy" | "ls" | "nn"
  LibraryOptions library;      // sindy, ls; default: polynomial degree 2
  StlsqOptions stlsq;          // kind sindy
  RidgeOptions ridge;          // kind ls
  NnOptions nn;                // kind nn
  bool sparse() const { return kind != "nn"; }
};

// Who chooses actions: the model-based agent (a learned model inside the planner) or the
// model-free DQN baseline, which ignores `model` and `planner` and learns from the costs.
struct AgentOptions {
  std::string kind = "mbrl";  // "mbrl" | "dqn"
  DqnOptions dqn;
  bool dqn_agent() const { return kind == "dqn"; }
};

struct RefitOptions {
  int64_t every = 25;         // automatic refit after this many new transitions; 0: manual only
  int64_t window = 400;       // most recent transitions to fit on; 0: the whole buffer
  int64_t min_samples = 100;  // no automatic refit below this buffer size
};

struct SessionConfig {
  std::string name;
  std::vector<std::string> state_names;
  std::vector<std::string> action_names;
  double dt = 0.05;
  Eigen::VectorXd u_low, u_high;
  std::vector<AnglePair> angles;
  ModelOptions model;
  AgentOptions agent;
  int64_t buffer_capacity = 100000;
  RefitOptions refit;
  PlannerOptions planner;
  Cost cost;
  int history_limit = 50;  // models kept in the history, oldest dropped first

  int state_dim() const { return static_cast<int>(state_names.size()); }
  int action_dim() const { return static_cast<int>(action_names.size()); }
  ControlProblem Problem() const;
  // All variable names, states then actions (the library's inputs).
  std::vector<std::string> variable_names() const;
};

// One fitted model and where it came from. Immutable once published.
struct ModelSnapshot {
  int64_t version = 0;
  int64_t at_transition = 0;  // buffer's total_pushed() when the fit's window was taken
  std::string kind;           // "sindy" | "ls" | "nn"
  std::shared_ptr<const SparseModel> model;  // sindy, ls (null for nn)
  std::shared_ptr<const NnModel> nn;         // nn (null otherwise)
  std::vector<std::string> features;         // sindy, ls
  std::vector<std::string> equations;        // sindy, ls
  ModelPtr dynamics() const { return model ? ModelPtr(model) : ModelPtr(nn); }
};
using SnapshotPtr = std::shared_ptr<const ModelSnapshot>;

// Durable storage of one session's changes (server/persistence.cpp keeps it in files; the core
// does no I/O). Transitions and Model are called under the session's data lock BEFORE the
// change reaches memory: when one throws, the request fails and nothing changes. Calls for
// one session never overlap.
class SessionJournal {
 public:
  virtual ~SessionJournal() = default;
  // The batch as it will be stored (t filled in).
  virtual void Transitions(std::span<const Transition> batch) = 0;
  // A fit about to be published (version and at_transition set).
  virtual void Model(const ModelSnapshot& snapshot) = 0;
  // Asked after a change was applied; true: call Snapshot now.
  virtual bool WantsSnapshot() const = 0;
  // The whole state after the changes so far (buffer contents and counters, model history
  // oldest first). A failure is the journal's to report: the changes are already in its log.
  virtual void Snapshot(const ReplayBuffer& buffer,
                        const std::vector<SnapshotPtr>& history) noexcept = 0;
};

// A stored session's state, for Session::Restore.
struct SessionRestore {
  std::vector<double> rows;          // transitions oldest first, ReplayBuffer::Stride doubles each
  int64_t total_pushed = 0;          // ≥ the rows (older ones were evicted from the buffer)
  std::vector<SnapshotPtr> history;  // oldest first; the last one is the current model
};

// GET .../transitions: stored transitions [start, start + n), oldest first.
struct TransitionPage {
  std::vector<Transition> transitions;
  int64_t start = 0;
  int64_t buffer_size = 0;
  int64_t total_pushed = 0;
};

struct PushResult {
  int accepted = 0;
  int64_t buffer_size = 0;
  int64_t model_version = 0;
  bool refit = false;
};

struct ActOptions {
  bool return_plan = false;
  bool explore = false;
  bool greedy = false;  // dqn: the greedy (evaluation) action; ignored by mbrl
};

struct ActResult {
  Eigen::VectorXd u;
  std::string source;  // "planner" | "exploration" | "policy" (dqn)
  int64_t model_version = 0;
  std::optional<double> expected_cost;  // planner only; nullopt when not finite
  Eigen::MatrixXd plan;                 // when return_plan and planned
};

class Session {
 public:
  // config must be valid (the server validates). Builds the library now, so a bad term fails
  // here with Error(kInvalidArgument).
  Session(std::string id, SessionConfig config, double created_at);

  const std::string& id() const { return id_; }
  const SessionConfig& config() const { return config_; }
  double created_at() const { return created_at_; }
  const FeatureLibrary& library() const { return library_; }

  // Validates the whole batch first (sizes, finiteness: message names "transitions[i].x"),
  // stores it whole, then refits if due. A transition without t gets the previous t + dt
  // (0 for the first ever).
  PushResult AddTransitions(const std::vector<Transition>& batch, const std::vector<bool>& has_t);
  // Fits on the most recent `window` transitions (nullopt: the configured window; 0: all).
  // Error(kNotReady) when they are fewer than min_fit_samples(); Error(kInvalidArgument) for a
  // dqn session, which has no dynamics model.
  SnapshotPtr Refit(std::optional<int64_t> window = std::nullopt);
  // The fewest transitions a fit needs: the library's feature count (sindy, ls) or
  // NnTrainer::kMinSamples (nn).
  int64_t min_fit_samples() const;

  ActResult Act(const Eigen::VectorXd& x, double t, const ActOptions& options);
  // Error(kNotReady) before the first fit; Error(kInvalidArgument) for a dqn session.
  Eigen::MatrixXd Predict(const Eigen::VectorXd& x, const Eigen::MatrixXd& u, double t) const;

  SnapshotPtr current_model() const;         // null before the first fit
  std::vector<SnapshotPtr> history() const;  // oldest first, at most history_limit
  int64_t buffer_size() const;
  int64_t model_version() const;
  // dqn sessions only (nullopt otherwise).
  std::optional<DqnStats> agent_stats() const;

  // Stored transitions from position `start` (0: the oldest held), at most `limit`.
  TransitionPage ReadTransitions(int64_t start, int64_t limit) const;
  int64_t total_pushed() const;

  // Persistence. Set the journal before the session is shared; null: in memory only.
  void set_journal(std::shared_ptr<SessionJournal> journal);
  // Loads a stored state into a fresh session (before it is shared; no journal calls): the
  // buffer and counters as stored, the model history as stored (no refit), the window
  // statistics rebuilt from the buffer, an nn trainer resumed from the current network, a
  // dqn agent rebuilt by observing the stored transitions in order.
  void Restore(SessionRestore state);

 private:
  // Requires data_mu_. Null only when `automatic` and the journal refused the model.
  SnapshotPtr FitLocked(int64_t window, bool automatic);
  void MaybeSnapshotLocked();  // requires data_mu_
  void RequireModelAgent(const char* what) const;

  std::string id_;
  SessionConfig config_;
  double created_at_;
  FeatureLibrary library_;
  ControlProblem problem_;

  mutable std::mutex data_mu_;  // buffer_, since_refit_, fits (serialised)
  ReplayBuffer buffer_;
  // sindy, ls: ΘᵀΘ, ΘᵀẊ of the configured refit window, kept as transitions arrive, so a
  // refit of that window solves p × p instead of re-reading it (when the Gram rule allows).
  std::unique_ptr<WindowStats> stats_;
  int64_t since_refit_ = 0;
  std::unique_ptr<NnTrainer> nn_trainer_;    // kind nn: the mutable network and Adam state
  std::shared_ptr<SessionJournal> journal_;  // null: in memory only

  mutable std::mutex model_mu_;  // current_, history_ (held only to copy or swap pointers)
  SnapshotPtr current_;
  std::deque<SnapshotPtr> history_;

  mutable std::mutex plan_mu_;  // planner_, explore_rng_, dqn_ (taken after data_mu_ if both)
  std::unique_ptr<Planner> planner_;
  Rng explore_rng_;
  std::unique_ptr<DqnAgent> dqn_;  // agent dqn
};

}  // namespace sindyrl
