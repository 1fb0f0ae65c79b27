#pragma once
// A session: one controller's replay buffer, its current model and model history, its
// planner, its cost. The server maps HTTP/JSON onto these methods; nothing here knows HTTP.
//
// Concurrency: transitions and refits of one session are serialised by the session; `act`
// takes the current immutable model (a shared_ptr copy) and plans without blocking a refit,
// which swaps in a new model when done. Sessions are independent of each other, except that
// their computations (plans, fits, a learner's training) take turns in the daemon's
// ComputeScheduler, each after the session's own lock.

#include <Eigen/Dense>
#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/random.hpp"
#include "learner/learner.hpp"
#include "learner/model_snapshot.hpp"
#include "planner/planner.hpp"
#include "replay/replay_buffer.hpp"
#include "session/compute_scheduler.hpp"
#include "session/session_activity.hpp"
#include "session/session_config.hpp"

namespace sindyrl {

// Durable storage of one session's changes (server/store/ keeps it in files; the core does no
// I/O). Transitions and Model are called under the session's data lock BEFORE the
// change reaches memory: when one throws, the request fails and nothing changes. Calls for
// one session never overlap.
class SessionJournal {
 public:
  virtual ~SessionJournal() = default;
  // The batch as it will be stored (t filled in).
  virtual void Transitions(std::span<const Transition> batch) = 0;
  // A fit about to be published (version and at_transition set).
  virtual void Model(const ModelSnapshot& snapshot) = 0;
  // A trained policy (dyna), after it is current. The one call that may come from the
  // learner's own thread, beside the others: the journal serialises it. Throws when it cannot
  // be stored (the policy stays served; a restart serves the last stored one).
  virtual void Policy(const PolicySnapshot& policy) { (void)policy; }
  // Asked after a change was applied, and before one is journaled; true: call Snapshot now.
  // (Before: a journal whose files may no longer match what was acknowledged, after a failed
  // sync, refuses changes until Snapshot has rewritten them from memory.)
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
  PolicyPtr policy;                  // dyna: the last stored policy, or null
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
  // An automatic refit that the fit itself refused (a mass-matrix model's det-M guard): why.
  // The previous model stays; the push succeeded.
  std::string refit_refused;
};

class Session final : private LearnerHost {
 public:
  // config must be valid (SessionConfig::Validate). Builds the learner now, so a bad library
  // term fails here with FieldError ("model.library.terms[2] ...").
  Session(std::string id, SessionConfig config, double created_at);
  // Stops the learner's own work (dyna's training) before anything it reports to goes.
  ~Session() override;
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  const std::string& id() const { return id_; }
  const SessionConfig& config() const { return config_; }
  double created_at() const { return created_at_; }
  // What learns from this session's transitions (learner/learner.hpp). Its own methods are
  // the session's to call; the const view is for reports and codecs.
  const Learner& learner() const { return *learner_; }
  // dyna: the newest trained policy (null before the first; always null for other agents).
  PolicyPtr policy() const { return learner_->policy(); }
  // Waits until the learner's background work (dyna's training) is done.
  void WaitForLearner() { learner_->WaitIdle(); }

  // Validates the whole batch first (sizes, finiteness: message names "transitions[i].x"),
  // stores it whole, then refits if due. A transition without t gets the previous t + dt
  // (0 for the first ever).
  PushResult AddTransitions(const std::vector<Transition>& batch, const std::vector<bool>& has_t);
  // Fits on the most recent `window` transitions (nullopt: the configured window; 0: all).
  // Error(kNotReady) when they are fewer than min_fit_samples(); Error(kInvalidArgument) when
  // the learner has no dynamics model (dqn).
  // draws: an ensemble's members' rows and features (POST .../refit), else drawn.
  SnapshotPtr Refit(std::optional<int64_t> window = std::nullopt,
                    const EnsembleDraws* draws = nullptr);
  int64_t min_fit_samples() const { return learner_->min_fit_samples(); }

  ActResult Act(const Eigen::VectorXd& x, double t, const ActOptions& options);
  // The states the model predicts under actions u (clipped to the bounds, as the planner's
  // and the environments' are). Error(kNotReady) before the first fit; Error(kInvalidArgument)
  // without a dynamics model.
  Eigen::MatrixXd Predict(const Eigen::VectorXd& x, const Eigen::MatrixXd& u, double t) const;

  SnapshotPtr current_model() const;         // null before the first fit
  std::vector<SnapshotPtr> history() const;  // oldest first, at most history_limit
  // Read without the data lock, so a metrics scrape never waits for a running fit.
  int64_t buffer_size() const { return stored_.load(std::memory_order_relaxed); }
  int64_t model_version() const;

  // Stored transitions from position `start` (0: the oldest held), at most `limit`.
  TransitionPage ReadTransitions(int64_t start, int64_t limit) const;
  int64_t total_pushed() const;

  // What the session did lately (stores, publishes), for watchers; never blocks the session.
  SessionActivity& activity() const { return activity_; }

  // Where this session's computations take turns, as `tenant`'s. Set before the session is
  // shared; null: they run at once.
  void set_scheduler(std::shared_ptr<ComputeScheduler> scheduler, std::string tenant);
  // A slot of the scheduler's for one computation (none without a scheduler): the session's
  // own methods take it; work on a snapshot outside them (linearize, lqr) takes it here.
  // (Also what the learner's own work takes its turns with: LearnerHost.)
  ComputeScheduler::Turn Compute() const override;

  // Persistence. Set the journal before the session is shared; null: in memory only.
  void set_journal(std::shared_ptr<SessionJournal> journal);
  // Loads a stored state into a fresh session (before it is shared; no journal calls): the
  // buffer and counters as stored, the model history as stored (no refit), then the learner
  // rebuilds what it keeps from them (Learner::Restore).
  void Restore(SessionRestore state);

 private:
  // Requires data_mu_. Null only when `automatic` and the journal refused the model.
  // An automatic fit that the learner refuses (Error kNotReady) returns null with the reason
  // in *refused instead of throwing.
  SnapshotPtr FitLocked(int64_t window, bool automatic, const EnsembleDraws* draws = nullptr,
                        std::string* refused = nullptr);
  void MaybeSnapshotLocked();  // requires data_mu_
  // LearnerHost: journals and announces a policy the learner made current.
  void PolicyPublished(const PolicyPtr& policy) override;
  void RequireModel(const char* what) const;

  std::string id_;
  SessionConfig config_;
  double created_at_;
  ControlProblem problem_;
  std::unique_ptr<Learner> learner_;  // fits and restores under data_mu_; Act beside them

  mutable std::mutex data_mu_;  // buffer_, since_refit_, learner_'s fits (serialised)
  ReplayBuffer buffer_;
  std::atomic<int64_t> stored_{0};  // buffer_.size(), kept under data_mu_
  int64_t since_refit_ = 0;
  std::shared_ptr<SessionJournal> journal_;  // null: in memory only

  mutable std::mutex model_mu_;  // current_, history_ (held only to copy or swap pointers)
  SnapshotPtr current_;
  std::deque<SnapshotPtr> history_;

  mutable std::mutex plan_mu_;        // planner_, explore_rng_ (taken after data_mu_ if both)
  std::unique_ptr<Planner> planner_;  // null without a dynamics model
  Rng explore_rng_;

  mutable SessionActivity activity_;
  std::shared_ptr<ComputeScheduler> scheduler_;
  std::string tenant_;
};

}  // namespace sindyrl
