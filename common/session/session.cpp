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

bool AllFinite(const Eigen::VectorXd& v) { return v.allFinite(); }

void CheckVector(const Eigen::VectorXd& v, Eigen::Index expected, const std::string& field,
                 const char* what) {
  if (v.size() != expected) {
    ThrowInvalid(field + " has " + std::to_string(v.size()) + " values; this session's " + what +
                 " has " + std::to_string(expected));
  }
  if (!AllFinite(v)) ThrowInvalid(field + " must contain only finite numbers");
}

}  // namespace

ControlProblem SessionConfig::Problem() const {
  ControlProblem p;
  p.dt = dt;
  p.u_low = u_low;
  p.u_high = u_high;
  p.angles = angles;
  p.cost = cost;
  return p;
}

std::vector<std::string> SessionConfig::variable_names() const {
  std::vector<std::string> names = state_names;
  names.insert(names.end(), action_names.begin(), action_names.end());
  return names;
}

Session::Session(std::string id, SessionConfig config, double created_at)
    : id_(std::move(id)),
      config_(std::move(config)),
      created_at_(created_at),
      problem_(config_.Problem()),
      buffer_(config_.state_dim(), config_.action_dim(), config_.buffer_capacity),
      explore_rng_(config_.planner.seed ^ kExploreSalt) {
  if (config_.agent.dqn_agent()) {
    dqn_ = std::make_unique<DqnAgent>(config_.state_dim(), problem_, config_.agent.dqn);
    return;
  }
  if (config_.model.sparse()) {
    library_ = FeatureLibrary(config_.model.library, config_.variable_names());
    stats_ = std::make_unique<WindowStats>(&library_, config_.state_dim(), config_.dt,
                                           config_.refit.window, config_.buffer_capacity);
  } else {
    nn_trainer_ =
        std::make_unique<NnTrainer>(config_.state_dim(), config_.action_dim(), config_.model.nn);
  }
  planner_ = MakePlanner(config_.planner);
}

int64_t Session::min_fit_samples() const {
  return config_.model.sparse() ? library_.size() : NnTrainer::kMinSamples;
}

void Session::RequireModelAgent(const char* what) const {
  if (dqn_) {
    ThrowInvalid(
        std::string(
            "this session's agent.kind is dqn, which learns no dynamics model, so it has no ") +
        what);
  }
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
  PushResult r;
  r.accepted = static_cast<int>(batch.size());
  if (dqn_) {
    // What the agent would refuse is refused before it is journaled: a restore replays the
    // journal into a fresh agent, which must accept all of it.
    for (size_t i = 0; i < timed.size(); ++i) {
      const std::string f = "transitions[" + std::to_string(i) + "]";
      if (!std::isfinite(timed[i].t)) ThrowInvalid(f + ".t must be a finite number");
      if (!std::isfinite(dqn_->Reward(timed[i]))) ThrowInvalid(f + " gives a non-finite cost");
    }
    if (journal_) journal_->Transitions(timed);
    {
      std::lock_guard agent_lock(plan_mu_);
      dqn_->Observe(std::span<const Transition>(timed));
    }
    for (const Transition& tr : timed) buffer_.Push(tr);
    r.buffer_size = buffer_.size();
    MaybeSnapshotLocked();
    return r;
  }
  if (journal_) journal_->Transitions(timed);
  const auto pushed = static_cast<int64_t>(timed.size());
  if (stats_) stats_->Retire(buffer_, pushed);
  for (const Transition& tr : timed) buffer_.Push(tr);
  if (stats_) stats_->Admit(buffer_, pushed);
  since_refit_ += static_cast<int64_t>(batch.size());
  const RefitOptions& rf = config_.refit;
  if (rf.every > 0 && since_refit_ >= rf.every && buffer_.size() >= rf.min_samples) {
    const int64_t window = rf.window;
    const int64_t available = window > 0 ? std::min(window, buffer_.size()) : buffer_.size();
    if (available >= min_fit_samples()) r.refit = FitLocked(window, true) != nullptr;
  }
  r.buffer_size = buffer_.size();
  r.model_version = model_version();
  MaybeSnapshotLocked();
  return r;
}

SnapshotPtr Session::Refit(std::optional<int64_t> window) {
  RequireModelAgent("model to refit");
  std::lock_guard lock(data_mu_);
  SnapshotPtr snapshot = FitLocked(window.value_or(config_.refit.window), false);
  MaybeSnapshotLocked();
  return snapshot;
}

void Session::MaybeSnapshotLocked() {
  if (journal_ && journal_->WantsSnapshot()) journal_->Snapshot(buffer_, history());
}

SnapshotPtr Session::FitLocked(int64_t window, bool automatic) {
  const int64_t rows = window > 0 ? std::min(window, buffer_.size()) : buffer_.size();
  if (rows < min_fit_samples()) {
    throw Error(ErrorCode::kNotReady,
                "the fit window holds " + std::to_string(rows) +
                    " transitions; this session's model needs at least " +
                    std::to_string(min_fit_samples()) +
                    (config_.model.sparse() ? " (one per library feature)" : ""));
  }
  auto snapshot = std::make_shared<ModelSnapshot>();
  snapshot->kind = config_.model.kind;
  snapshot->at_transition = buffer_.total_pushed();
  if (config_.model.sparse()) {
    const bool ls = config_.model.kind == "ls";
    // The statistics' window when it is the one asked for and the Gram rule allows it (see
    // optimizer/gram_stlsq.hpp); else the exact fit on the window's data.
    std::optional<FitResult> fit;
    const int64_t effective =
        window > 0 ? std::min(window, buffer_.capacity()) : buffer_.capacity();
    if (effective == stats_->window()) {
      fit = ls ? TryFitRidgeGram(stats_->stats(), config_.model.ridge, stats_->drift())
               : TryFitStlsqGram(stats_->stats(), config_.model.stlsq, stats_->drift());
    }
    if (!fit) {
      const TransitionBatch data = buffer_.Recent(window);
      Eigen::MatrixXd theta;
      library_.Evaluate(data.x, data.u, &theta);
      const Eigen::MatrixXd xdot = (data.x_next - data.x) / config_.dt;
      fit = ls ? FitRidge(theta, xdot, config_.model.ridge)
               : FitStlsq(theta, xdot, config_.model.stlsq);
    }
    snapshot->features = library_.names();
    snapshot->equations =
        FormatEquations(fit->coefficients, snapshot->features, config_.state_names);
    snapshot->model = std::make_shared<SparseModel>(
        config_.model.kind, library_, config_.state_dim(), config_.action_dim(), std::move(*fit));
  } else {
    snapshot->nn = nn_trainer_->Fit(buffer_.Recent(window), config_.dt);
  }
  // Only fits change current_, and they are serialised by data_mu_: the version is known now.
  snapshot->version = model_version() + 1;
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
  std::lock_guard model_lock(model_mu_);
  current_ = snapshot;
  history_.push_back(snapshot);
  while (static_cast<int>(history_.size()) > config_.history_limit) history_.pop_front();
  return snapshot;
}

ActResult Session::Act(const Eigen::VectorXd& x, double t, const ActOptions& options) {
  CheckVector(x, config_.state_dim(), "x", "state");
  if (!std::isfinite(t)) ThrowInvalid("t must be a finite number");
  ActResult r;
  if (dqn_) {
    std::lock_guard lock(plan_mu_);
    DqnAction a = dqn_->Act(x, t, options.greedy);
    r.u = std::move(a.u);
    r.source = std::move(a.source);
    return r;
  }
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
  PlanResult plan = planner_->Plan(*snapshot->dynamics(), problem_, x, t);
  r.u = plan.action;
  r.source = "planner";
  r.model_version = snapshot->version;
  if (std::isfinite(plan.expected_cost)) r.expected_cost = plan.expected_cost;
  if (options.return_plan) r.plan = std::move(plan.plan);
  return r;
}

Eigen::MatrixXd Session::Predict(const Eigen::VectorXd& x, const Eigen::MatrixXd& u,
                                 double t) const {
  RequireModelAgent("model to predict with");
  CheckVector(x, config_.state_dim(), "x", "state");
  if (u.cols() != config_.action_dim()) {
    ThrowInvalid("u rows must have " + std::to_string(config_.action_dim()) + " values");
  }
  if (!u.allFinite()) ThrowInvalid("u must contain only finite numbers");
  const SnapshotPtr snapshot = current_model();
  if (!snapshot)
    throw Error(ErrorCode::kNotReady,
                "this session has no fitted model yet; push transitions and refit first");
  return Rollout(*snapshot->dynamics(), problem_, x, t, u);
}

SnapshotPtr Session::current_model() const {
  std::lock_guard lock(model_mu_);
  return current_;
}

std::vector<SnapshotPtr> Session::history() const {
  std::lock_guard lock(model_mu_);
  return {history_.begin(), history_.end()};
}

int64_t Session::buffer_size() const {
  std::lock_guard lock(data_mu_);
  return buffer_.size();
}

int64_t Session::model_version() const {
  std::lock_guard lock(model_mu_);
  return current_ ? current_->version : 0;
}

}  // namespace sindyrl

namespace sindyrl {

std::optional<DqnStats> Session::agent_stats() const {
  if (!dqn_) return std::nullopt;
  std::lock_guard lock(plan_mu_);
  return dqn_->stats();
}

}  // namespace sindyrl

namespace sindyrl {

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

void Session::set_journal(std::shared_ptr<SessionJournal> journal) {
  std::lock_guard lock(data_mu_);
  journal_ = std::move(journal);
}

void Session::Restore(SessionRestore state) {
  std::lock_guard lock(data_mu_);
  buffer_.Restore(std::move(state.rows), state.total_pushed);
  if (dqn_) {
    // Observe is deterministic given the transitions (its minibatch draws have their own
    // stream), so the networks come back as they were when nothing was evicted.
    std::lock_guard agent_lock(plan_mu_);
    for (int64_t i = 0; i < buffer_.size(); ++i) dqn_->Observe(buffer_.At(i));
  }
  if (stats_ && !buffer_.empty()) stats_->Rebuild(buffer_);
  {
    std::lock_guard model_lock(model_mu_);
    history_.assign(state.history.begin(), state.history.end());
    while (static_cast<int>(history_.size()) > config_.history_limit) history_.pop_front();
    current_ = history_.empty() ? nullptr : history_.back();
    since_refit_ = buffer_.total_pushed() - (current_ ? current_->at_transition : 0);
  }
  if (nn_trainer_ && current_ && current_->nn) nn_trainer_->Resume(*current_->nn);
}

}  // namespace sindyrl
