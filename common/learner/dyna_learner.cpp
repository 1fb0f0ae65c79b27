#include "learner/dyna_learner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/error.hpp"

namespace sindyrl {
namespace {

// The trainer's own stream, apart from the planner's and the exploration's.
constexpr uint64_t kTrainSalt = 0xd1a7a5eedf00dULL;
// Start states handed to a training: at most this many, spread over the buffer.
constexpr int64_t kMaxStarts = 4096;
// Starts the published returns (network and sparse) are measured on.
constexpr Eigen::Index kEvalStarts = 64;

Eigen::MatrixXd StartStates(const ReplayBuffer& buffer, int nx, const DynaOptions& o) {
  int64_t n = buffer.size();
  if (o.start == DynaOptions::Start::kInitial) n = std::min(n, DynaOptions::kInitialStates);
  const int64_t rows = std::min(n, kMaxStarts);
  Eigen::MatrixXd starts(rows, nx);
  for (int64_t r = 0; r < rows; ++r) {
    // Evenly spread, oldest first: position r·n/rows.
    const int64_t i = rows == n ? r : r * n / rows;
    starts.row(r) = buffer.At(i).x.transpose();
  }
  return starts;
}

}  // namespace

DynaLearner::DynaLearner(const SessionConfig& config, std::unique_ptr<Learner> model_learner)
    : config_(config),
      options_(config.agent.dyna),
      problem_(config.Problem()),
      model_(std::move(model_learner)),
      trainer_options_(options_.trainer),
      rng_(options_.trainer.seed ^ kTrainSalt) {
  // The policy's rollouts step the model as the session's planner does.
  trainer_options_.integrator = config.planner.integrator;
  if (options_.train == DynaOptions::Train::kBackground) worker_ = std::thread([this] { Run(); });
}

DynaLearner::~DynaLearner() { Stop(); }

void DynaLearner::Stop() {
  {
    std::lock_guard lock(queue_mu_);
    stop_ = true;
    pending_.reset();
  }
  queue_cv_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void DynaLearner::Published(const ReplayBuffer& buffer, const SnapshotPtr& model) {
  Job job{model, StartStates(buffer, config_.state_dim(), options_)};
  if (job.starts.rows() == 0) return;
  if (options_.train == DynaOptions::Train::kSync) {
    std::lock_guard lock(train_mu_);
    TrainLocked(job);
    return;
  }
  {
    std::lock_guard lock(queue_mu_);
    if (stop_) return;
    pending_ = std::move(job);  // a model still waiting is superseded
  }
  queue_cv_.notify_all();
}

void DynaLearner::Run() {
  for (;;) {
    Job job;
    {
      std::unique_lock lock(queue_mu_);
      queue_cv_.wait(lock, [&] { return stop_ || pending_.has_value(); });
      if (stop_) return;
      job = std::move(*pending_);
      pending_.reset();
      busy_ = true;
    }
    try {
      std::lock_guard lock(train_mu_);
      TrainLocked(job);
    } catch (...) {
      // A training that fails (a model that cannot be differentiated, a journal that refuses)
      // leaves the previous policy served; the next model tries again.
    }
    {
      std::lock_guard lock(queue_mu_);
      busy_ = false;
    }
    queue_cv_.notify_all();
  }
}

void DynaLearner::WaitIdle() {
  std::unique_lock lock(queue_mu_);
  queue_cv_.wait(lock, [&] { return stop_ || (!busy_ && !pending_.has_value()); });
}

void DynaLearner::TrainLocked(const Job& job) {
  const auto started = std::chrono::steady_clock::now();
  if (!trainer_) {
    trainer_ =
        MakePolicyTrainer(trainer_options_, config_.state_dim(), config_.u_low, config_.u_high);
  }
  const ModelPtr model = job.model->dynamics();
  TrainResult total;
  for (int64_t left = options_.steps_per_fit; left > 0;) {
    {
      std::lock_guard lock(queue_mu_);
      if (stop_) return;
    }
    TrainResult r;
    {
      const ComputeScheduler::Turn turn = host_ ? host_->Compute() : ComputeScheduler::Turn();
      // One step asked is one whole iteration taken (a trainer runs at least one): a turn of
      // the scheduler per iteration, its size the trainer's own (r.surrogate_steps).
      r = trainer_->Train(*model, problem_, job.starts, 1, &rng_);
    }
    total.iterations += r.iterations;
    total.surrogate_steps += r.surrogate_steps;
    total.surrogate_return = r.surrogate_return;
    total.diverged += r.diverged;
    left -= std::max<int64_t>(r.surrogate_steps, 1);
  }

  auto snap = std::make_shared<PolicySnapshot>();
  const PolicyPtr previous = policy();
  snap->version = previous ? previous->version + 1 : 1;
  snap->model_version = job.model->version;
  snap->trainer = trainer_->kind();
  snap->policy = trainer_->policy();
  if (const Mlp* value = trainer_->value()) {
    snap->value = *value;
    snap->value_scale = trainer_->value_scale();
  }
  {
    const ComputeScheduler::Turn turn = host_ ? host_->Compute() : ComputeScheduler::Turn();
    // The same starts for the network's and the sparse policy's returns: the first rows of a
    // fixed spread over the training's starts.
    const Eigen::Index n = std::min<Eigen::Index>(kEvalStarts, job.starts.rows());
    Eigen::MatrixXd eval(n, job.starts.cols());
    for (Eigen::Index r = 0; r < n; ++r) eval.row(r) = job.starts.row(r * job.starts.rows() / n);
    const int length = trainer_options_.rollout_length;
    const Integrator integrator = trainer_options_.integrator;
    snap->policy_return = EvaluatePolicy(snap->policy, *model, problem_, integrator, eval, length);
    try {
      SparsePolicyFit fit = FitSparsePolicy(snap->policy, *model, problem_, integrator, job.starts,
                                            length, config_.state_names, options_.sparse, &rng_);
      snap->sparse = std::move(fit.policy);
      snap->sparse_error = fit.error;
      const SparsePolicy& sp = snap->sparse;
      snap->sparse_return =
          EvaluateActor([&](const Eigen::MatrixXd& x, Eigen::MatrixXd* u) { sp.Act(x, u); }, *model,
                        problem_, integrator, eval, length);
    } catch (const Error&) {
      snap->sparse = SparsePolicy();  // no distillation this time; the network still serves
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  snap->iterations = (previous ? previous->iterations : 0) + total.iterations;
  snap->surrogate_steps = (previous ? previous->surrogate_steps : 0) + total.surrogate_steps;
  snap->seconds = (previous ? previous->seconds : 0) + seconds;
  if (previous) snap->history = previous->history;
  snap->history.push_back(PolicyTraining{snap->version, snap->model_version, total.surrogate_return,
                                         seconds, total.surrogate_steps});
  if (snap->history.size() > PolicySnapshot::kHistory) {
    snap->history.erase(snap->history.begin());
  }
  PolicyPtr published = std::move(snap);
  {
    std::lock_guard lock(policy_mu_);
    published_ = published;
  }
  if (host_) host_->PolicyPublished(published);
}

void DynaLearner::RestorePolicy(const PolicyPtr& policy) {
  if (!policy) return;
  {
    std::lock_guard lock(policy_mu_);
    published_ = policy;
  }
  std::lock_guard lock(train_mu_);
  trainer_ =
      MakePolicyTrainer(trainer_options_, config_.state_dim(), config_.u_low, config_.u_high);
  trainer_->Load(policy->policy, policy->value ? &*policy->value : nullptr);
}

PolicyPtr DynaLearner::policy() const {
  std::lock_guard lock(policy_mu_);
  return published_;
}

std::optional<ActResult> DynaLearner::Act(const Eigen::VectorXd& x, double /*t*/,
                                          const ActOptions& options) {
  if (options.explore || options_.act != DynaOptions::ActMode::kPolicy) return std::nullopt;
  const PolicyPtr p = policy();
  if (!p) return std::nullopt;  // before the first trained policy the planner acts
  ActResult r;
  const bool sparse = options_.serve == DynaOptions::Serve::kSparse && !p->sparse.empty();
  r.u = sparse ? p->sparse.Act(x) : p->policy.Act(x);
  r.source = "policy";
  r.model_version = p->model_version;
  r.policy_version = p->version;
  return r;
}

std::optional<PlanGuidance> DynaLearner::PlanGuide(const DynamicsModel& model,
                                                   const ControlProblem& problem,
                                                   const Eigen::VectorXd& x, double t,
                                                   int horizon) const {
  if (options_.act != DynaOptions::ActMode::kGuided) return std::nullopt;
  const PolicyPtr p = policy();
  if (!p) return std::nullopt;
  const bool sparse = options_.serve == DynaOptions::Serve::kSparse && !p->sparse.empty();
  Eigen::MatrixXd actions(horizon, problem.u_low.size());
  Eigen::MatrixXd state = x.transpose(), u, next;
  PolicyWorkspace ws;
  StepScratch scratch;
  for (int k = 0; k < horizon; ++k) {
    if (sparse) {
      p->sparse.Act(state, &u);
    } else {
      p->policy.Act(state, &u, &ws);
    }
    actions.row(k) = u.row(0);
    StepBatch(model, problem, trainer_options_.integrator, state, u, t + k * problem.dt, &next,
              &scratch);
    // Past a non-finite state the policy has nothing to say: hold the last action.
    if (!next.allFinite()) {
      for (int j = k + 1; j < horizon; ++j) actions.row(j) = u.row(0);
      break;
    }
    state = next;
  }
  return PlanGuidance{std::move(actions), options_.terminal == DynaOptions::Terminal::kValue
                                              ? ValueTerminalCost(p)
                                              : nullptr};
}

}  // namespace sindyrl
