#include "session/session.hpp"

#include <cmath>
#include <limits>
#include <span>

#include "core/error.hpp"

namespace sindyrl {
namespace {

// The exploration stream is separate from the planner's, so exploring does not shift the
// planner's draws (and the other way round).
constexpr uint64_t kExploreSalt = 0x5eed0fe7c0ffee11ULL;

void CheckVector(const Eigen::VectorXd& v, Eigen::Index expected, const std::string& field,
                 const char* what) {
  if (v.size() != expected) {
    ThrowInvalid(field + " has " + std::to_string(v.size()) + " values; this session's " + what +
                 " has " + std::to_string(expected));
  }
  if (!v.allFinite()) ThrowInvalid(field + " must contain only finite numbers");
}

}  // namespace

Session::Session(std::string id, SessionConfig config, double created_at)
    : id_(std::move(id)),
      config_(std::move(config)),
      created_at_(created_at),
      problem_(config_.Problem()),
      learner_(MakeLearner(config_)),
      buffer_(config_.state_dim(), config_.action_dim(), config_.buffer_capacity),
      explore_rng_(config_.planner.seed ^ kExploreSalt) {
  if (learner_->has_model()) planner_ = MakePlanner(config_.planner);
  learner_->Attach(this);
}

Session::~Session() { learner_->Stop(); }

void Session::PolicyPublished(const PolicyPtr& policy) {
  activity_.PolicyPublished(policy->version);
  if (journal_) journal_->Policy(*policy);
}

void Session::RequireModel(const char* what) const {
  if (!learner_->has_model()) ThrowInvalid(learner_->no_model_reason() + ", so it has no " + what);
}

PushResult Session::AddTransitions(const std::vector<Transition>& batch,
                                   const std::vector<bool>& has_t) {
  for (size_t i = 0; i < batch.size(); ++i) {
    const std::string f = "transitions[" + std::to_string(i) + "]";
    CheckVector(batch[i].x, config_.state_dim(), f + ".x", "state");
    CheckVector(batch[i].u, config_.action_dim(), f + ".u", "action");
    CheckVector(batch[i].x_next, config_.state_dim(), f + ".x_next", "state");
    if (i < has_t.size() && has_t[i] && !std::isfinite(batch[i].t)) {
      ThrowInvalid(f + ".t must be a finite number");
    }
  }
  std::lock_guard lock(data_mu_);
  std::vector<Transition> timed(batch);
  double t = buffer_.empty() ? -config_.dt : buffer_.last_t();
  for (size_t i = 0; i < timed.size(); ++i) {
    if (!(i < has_t.size() && has_t[i])) {
      timed[i].t = t + config_.dt;
      // Found by the fuzzer: a huge previous t plus dt overflows, and inf must not be stored.
      if (!std::isfinite(timed[i].t)) {
        ThrowInvalid("transitions[" + std::to_string(i) +
                     "].t is not given and the previous t + dt is not finite; give t");
      }
    }
    t = timed[i].t;
  }
  learner_->Check(timed);
  MaybeSnapshotLocked();  // a journal that lost track of its files rewrites them first
  if (journal_) journal_->Transitions(timed);
  const auto pushed = static_cast<int64_t>(timed.size());
  learner_->Retire(buffer_, pushed);
  for (const Transition& tr : timed) buffer_.Push(tr);
  stored_.store(buffer_.size(), std::memory_order_relaxed);
  activity_.TransitionsStored(buffer_.total_pushed(), buffer_.size());
  {
    const ComputeScheduler::Turn turn = Compute();
    learner_->Admit(buffer_, timed);
  }

  PushResult r;
  r.accepted = static_cast<int>(batch.size());
  if (learner_->has_model()) {
    since_refit_ += pushed;
    const RefitOptions& rf = config_.refit;
    if (rf.every > 0 && since_refit_ >= rf.every && buffer_.size() >= rf.min_samples) {
      const int64_t window = rf.window;
      const int64_t available = window > 0 ? std::min(window, buffer_.size()) : buffer_.size();
      if (available >= min_fit_samples()) {
        r.refit = FitLocked(window, true, nullptr, &r.refit_refused) != nullptr;
      }
    }
  }
  r.buffer_size = buffer_.size();
  r.model_version = model_version();
  MaybeSnapshotLocked();
  return r;
}

SnapshotPtr Session::Refit(std::optional<int64_t> window, const EnsembleDraws* draws) {
  RequireModel("model to refit");
  std::lock_guard lock(data_mu_);
  MaybeSnapshotLocked();  // as in AddTransitions: before the fit, which may be long
  SnapshotPtr snapshot = FitLocked(window.value_or(config_.refit.window), false, draws);
  MaybeSnapshotLocked();
  return snapshot;
}

void Session::MaybeSnapshotLocked() {
  if (journal_ && journal_->WantsSnapshot()) journal_->Snapshot(buffer_, history());
}

SnapshotPtr Session::FitLocked(int64_t window, bool automatic, const EnsembleDraws* draws,
                               std::string* refused) {
  const int64_t rows = window > 0 ? std::min(window, buffer_.size()) : buffer_.size();
  if (rows < min_fit_samples()) {
    throw Error(ErrorCode::kNotReady, "the fit window holds " + std::to_string(rows) +
                                          " transitions; this session's model needs at least " +
                                          std::to_string(min_fit_samples()) +
                                          learner_->min_fit_note());
  }
  auto snapshot = std::make_shared<ModelSnapshot>();
  snapshot->at_transition = buffer_.total_pushed();
  // Only fits change current_, and they are serialised by data_mu_: the version is known now.
  snapshot->version = model_version() + 1;
  {
    const ComputeScheduler::Turn turn = Compute();
    try {
      snapshot->model = learner_->Fit(buffer_, FitRequest{window, snapshot->version, draws});
    } catch (const Error& e) {
      // A refused fit (the det-M guard) keeps the previous model; an automatic refit's push
      // succeeds, and the next push tries again.
      if (!automatic || !refused || e.code() != ErrorCode::kNotReady) throw;
      *refused = e.what();
      return nullptr;
    }
  }
  if (journal_) {
    try {
      journal_->Model(*snapshot);
    } catch (...) {
      // An automatic refit's push is already stored: it succeeds without the new model, and
      // the next push tries the refit again (since_refit_ is kept).
      if (!automatic) throw;
      return nullptr;
    }
  }
  since_refit_ = 0;
  {
    std::lock_guard model_lock(model_mu_);
    current_ = snapshot;
    history_.push_back(snapshot);
    while (static_cast<int>(history_.size()) > config_.history_limit) history_.pop_front();
    activity_.ModelPublished(snapshot->version);
  }
  // dyna trains on it now (sync) or queues it (background). A training that fails leaves the
  // model published and the previous policy served: the fit's request still succeeds.
  try {
    learner_->Published(buffer_, snapshot);
  } catch (const std::exception&) {
  }
  return snapshot;
}

ActResult Session::Act(const Eigen::VectorXd& x, double t, const ActOptions& options) {
  CheckVector(x, config_.state_dim(), "x", "state");
  if (!std::isfinite(t)) ThrowInvalid("t must be a finite number");
  {
    // A learner that acts on its own (dqn) computes here; the others plan below.
    std::optional<ComputeScheduler::Turn> turn;
    if (!learner_->has_model()) turn.emplace(Compute());
    if (std::optional<ActResult> own = learner_->Act(x, t, options)) return std::move(*own);
  }
  ActResult r;
  const SnapshotPtr snapshot = current_model();
  std::lock_guard lock(plan_mu_);
  if (!snapshot || options.explore) {
    r.u.resize(config_.action_dim());
    for (int j = 0; j < config_.action_dim(); ++j) {
      r.u(j) = explore_rng_.Uniform(config_.u_low(j), config_.u_high(j));
    }
    r.source = "exploration";
    r.model_version = snapshot ? snapshot->version : 0;
    return r;
  }
  // The turn after plan_mu_: acts queued on this session wait here without holding a slot.
  const ComputeScheduler::Turn turn = Compute();
  const ModelPtr model = snapshot->dynamics();
  if (std::optional<PlanGuidance> guide =
          learner_->PlanGuide(*model, problem_, x, t, config_.planner.horizon)) {
    planner_->Guide(guide->actions, std::move(guide->terminal));
  }
  PlanResult plan = planner_->Plan(*model, problem_, x, t);
  r.u = plan.action;
  r.source = "planner";
  r.model_version = snapshot->version;
  if (std::isfinite(plan.expected_cost)) r.expected_cost = plan.expected_cost;
  if (options.return_plan) {
    r.plan = std::move(plan.plan);
    r.states = std::move(plan.states);
    r.gains = std::move(plan.gains);
  }
  return r;
}

Eigen::MatrixXd Session::Predict(const Eigen::VectorXd& x, const Eigen::MatrixXd& u,
                                 double t) const {
  RequireModel("model to predict with");
  CheckVector(x, config_.state_dim(), "x", "state");
  if (u.cols() != config_.action_dim()) {
    ThrowInvalid("u rows must have " + std::to_string(config_.action_dim()) + " values");
  }
  if (!u.allFinite()) ThrowInvalid("u must contain only finite numbers");
  const SnapshotPtr snapshot = current_model();
  if (!snapshot)
    throw Error(ErrorCode::kNotReady,
                "this session has no fitted model yet; push transitions and refit first");
  // Clipped to the bounds, as act's answers and the environments' actions are.
  Eigen::MatrixXd clipped = u;
  for (Eigen::Index j = 0; j < clipped.cols(); ++j) {
    clipped.col(j) = clipped.col(j).cwiseMax(config_.u_low(j)).cwiseMin(config_.u_high(j));
  }
  const ComputeScheduler::Turn turn = Compute();
  return Rollout(*snapshot->dynamics(), problem_, x, t, clipped, config_.planner.integrator);
}

SnapshotPtr Session::current_model() const {
  std::lock_guard lock(model_mu_);
  return current_;
}

std::vector<SnapshotPtr> Session::history() const {
  std::lock_guard lock(model_mu_);
  return {history_.begin(), history_.end()};
}

int64_t Session::model_version() const {
  std::lock_guard lock(model_mu_);
  return current_ ? current_->version : 0;
}

TransitionPage Session::ReadTransitions(int64_t start, int64_t limit) const {
  std::lock_guard lock(data_mu_);
  TransitionPage page;
  page.start = start;
  page.buffer_size = buffer_.size();
  page.total_pushed = buffer_.total_pushed();
  const int64_t end = std::min(buffer_.size(), start + std::max<int64_t>(limit, 0));
  for (int64_t i = std::max<int64_t>(start, 0); i < end; ++i) {
    page.transitions.push_back(buffer_.At(i));
  }
  return page;
}

int64_t Session::total_pushed() const {
  std::lock_guard lock(data_mu_);
  return buffer_.total_pushed();
}

ComputeScheduler::Turn Session::Compute() const {
  return scheduler_ ? scheduler_->Enter(tenant_) : ComputeScheduler::Turn();
}

void Session::set_scheduler(std::shared_ptr<ComputeScheduler> scheduler, std::string tenant) {
  scheduler_ = std::move(scheduler);
  tenant_ = std::move(tenant);
}

void Session::set_journal(std::shared_ptr<SessionJournal> journal) {
  std::lock_guard lock(data_mu_);
  journal_ = std::move(journal);
}

void Session::Restore(SessionRestore state) {
  std::lock_guard lock(data_mu_);
  buffer_.Restore(std::move(state.rows), state.total_pushed);
  stored_.store(buffer_.size(), std::memory_order_relaxed);
  {
    std::lock_guard model_lock(model_mu_);
    history_.assign(state.history.begin(), state.history.end());
    while (static_cast<int>(history_.size()) > config_.history_limit) history_.pop_front();
    current_ = history_.empty() ? nullptr : history_.back();
    since_refit_ = buffer_.total_pushed() - (current_ ? current_->at_transition : 0);
  }
  activity_.Restored(buffer_.total_pushed(), buffer_.size(), current_ ? current_->version : 0,
                     state.policy ? state.policy->version : 0);
  learner_->Restore(buffer_, current_.get());
  learner_->RestorePolicy(state.policy);
}

}  // namespace sindyrl
