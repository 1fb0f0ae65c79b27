#include "agent/dqn.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"

namespace sindyrl {
namespace {

// Separate streams, so greedy evaluation or extra Act calls never shift the minibatches.
constexpr uint64_t kExploreSalt = 0x9e3779b97f4a7c15ULL;
constexpr uint64_t kSampleSalt = 0xd1b54a32d192ed03ULL;
constexpr double kLossAverage = 0.01;

std::span<Eigen::MatrixXd> Buffers(MlpWorkspace* ws, const Mlp& net) {
  if (ws->a.size() < net.layers().size()) ws->a.resize(net.layers().size());
  return std::span<Eigen::MatrixXd>(ws->a);
}

}  // namespace

const char* DqnObservationName(DqnObservation o) {
  return o == DqnObservation::kStateReference ? "state+reference" : "state";
}

std::optional<DqnObservation> ParseDqnObservation(std::string_view name) {
  if (name == "state") return DqnObservation::kState;
  if (name == "state+reference") return DqnObservation::kStateReference;
  return std::nullopt;
}

const char* DqnLossName(DqnLoss l) { return l == DqnLoss::kSquared ? "squared" : "huber"; }

std::optional<DqnLoss> ParseDqnLoss(std::string_view name) {
  if (name == "huber") return DqnLoss::kHuber;
  if (name == "squared") return DqnLoss::kSquared;
  return std::nullopt;
}

Issue DqnOptions::Validate() const {
  if (hidden.empty() || hidden.size() > 8)
    return FieldIssue{"hidden", "must list 1 to 8 hidden layer sizes"};
  for (size_t i = 0; i < hidden.size(); ++i) {
    if (hidden[i] < 1 || hidden[i] > 1024) {
      return FieldIssue{"hidden[" + std::to_string(i) + "]", IntegerRange(1, 1024)};
    }
  }
  if (actions < 2 || actions > 1001) return FieldIssue{"actions", IntegerRange(2, 1001)};
  if (!(epsilon_start >= 0 && epsilon_start <= 1)) {
    return FieldIssue{"epsilon_start", "must be in [0, 1]"};
  }
  if (!(epsilon_min >= 0 && epsilon_min <= epsilon_start)) {
    return FieldIssue{"epsilon_min", "must be in [0, epsilon_start]"};
  }
  if (!(epsilon_decay > 0 && epsilon_decay <= 1)) {
    return FieldIssue{"epsilon_decay", "must be in (0, 1]"};
  }
  if (buffer_capacity < 1 || buffer_capacity > 1000000) {
    return FieldIssue{"buffer_capacity", IntegerRange(1, 1000000)};
  }
  if (!(gamma >= 0 && gamma < 1)) return FieldIssue{"gamma", "must be in [0, 1)"};
  if (!(lr > 0 && lr <= 1)) return FieldIssue{"lr", "must be a number in (0, 1]"};
  if (batch_size < 1 || batch_size > 4096 || batch_size > buffer_capacity) {
    return FieldIssue{"batch_size", IntegerRange(1, 4096) + " and at most buffer_capacity"};
  }
  if (target_sync < 1 || target_sync > 1000000) {
    return FieldIssue{"target_sync", IntegerRange(1, 1000000)};
  }
  return std::nullopt;
}

std::vector<SineReference> DqnReferences(const Cost& cost, DqnObservation observation) {
  std::vector<SineReference> out;
  if (observation != DqnObservation::kStateReference) return out;
  for (const CostTerm& term : cost.terms()) {
    if (term.kind == CostTerm::Kind::kStateReference) out.push_back(term.reference);
  }
  return out;
}

int DqnObservationSize(int state_dim, const Cost& cost, DqnObservation observation) {
  return state_dim + 2 * static_cast<int>(DqnReferences(cost, observation).size());
}

std::vector<int> DqnLayerSizes(int observation_size, const DqnOptions& options) {
  std::vector<int> sizes{observation_size};
  sizes.insert(sizes.end(), options.hidden.begin(), options.hidden.end());
  sizes.push_back(options.actions);
  return sizes;
}

DqnAgent::DqnAgent(int state_dim, const ControlProblem& problem, const DqnOptions& options)
    : options_(options),
      nx_(state_dim),
      dt_(problem.dt),
      cost_(problem.cost),
      explore_rng_(options.seed ^ kExploreSalt),
      sample_rng_(options.seed ^ kSampleSalt),
      epsilon_(options.epsilon_start) {
  if (const Issue issue = options_.Validate()) throw FieldError(*issue);
  if (problem.u_low.size() != 1 || problem.u_high.size() != 1) {
    ThrowInvalid("agent.kind \"dqn\" supports exactly one action; this session has " +
                 std::to_string(problem.u_low.size()));
  }
  const double lo = problem.u_low(0), hi = problem.u_high(0);
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi)) {
    ThrowInvalid("agent.kind \"dqn\" needs finite action bounds with low < high");
  }
  if (nx_ < 1) ThrowInvalid("agent.kind \"dqn\" needs at least one state");
  if (!(dt_ > 0 && std::isfinite(dt_))) ThrowInvalid("dt must be a finite number > 0");
  references_ = DqnReferences(cost_, options_.observation);
  if (options_.observation == DqnObservation::kStateReference) {
    if (references_.empty()) {
      throw FieldError({"observation",
                        "state+reference needs a cost term with a sine reference; this cost has "
                        "none"});
    }
  }
  obs_dim_ = nx_ + 2 * static_cast<int>(references_.size());
  grid_ = Eigen::VectorXd::LinSpaced(options_.actions, lo, hi);

  Rng init_rng(options_.seed);
  online_ = Mlp(DqnLayerSizes(obs_dim_, options_), options_.init, &init_rng);
  target_ = online_;
  AdamOptions adam;
  adam.lr = options_.lr;
  adam_ = Adam(online_, adam);
}

void DqnAgent::CheckState(const Eigen::VectorXd& x, const std::string& field) const {
  if (x.size() != nx_) {
    ThrowInvalid(field + " has " + std::to_string(x.size()) + " values; this session's state has " +
                 std::to_string(nx_));
  }
  if (!x.allFinite()) ThrowInvalid(field + " must contain only finite numbers");
}

void DqnAgent::Check(const Transition& tr, const std::string& field) const {
  CheckState(tr.x, field + ".x");
  CheckState(tr.x_next, field + ".x_next");
  if (tr.u.size() != 1) {
    ThrowInvalid(field + ".u has " + std::to_string(tr.u.size()) +
                 " values; this session's action has 1");
  }
  if (!tr.u.allFinite()) ThrowInvalid(field + ".u must contain only finite numbers");
  if (!std::isfinite(tr.t)) ThrowInvalid(field + ".t must be a finite number");
  if (!std::isfinite(Reward(tr))) ThrowInvalid(field + " gives a non-finite cost");
}

Eigen::VectorXd DqnAgent::Observation(const Eigen::VectorXd& x, double t) const {
  Eigen::VectorXd obs(obs_dim_);
  obs.head(nx_) = x;
  for (size_t k = 0; k < references_.size(); ++k) {
    obs(nx_ + 2 * static_cast<Eigen::Index>(k)) = references_[k](t);
    obs(nx_ + 2 * static_cast<Eigen::Index>(k) + 1) = references_[k].Rate(t);
  }
  return obs;
}

double DqnAgent::Reward(const Transition& tr) const {
  return -cost_.Evaluate(tr.x_next, tr.u, tr.t + dt_);
}

Eigen::VectorXd DqnAgent::QValues(const Eigen::VectorXd& x, double t) {
  const Eigen::RowVectorXd obs = Observation(x, t).transpose();
  return online_.Forward(obs, Buffers(&ws_, online_)).row(0).transpose();
}

DqnAction DqnAgent::Act(const Eigen::VectorXd& x, double t, bool greedy) {
  CheckState(x, "x");
  if (!std::isfinite(t)) ThrowInvalid("t must be a finite number");
  DqnAction a;
  if (!greedy && explore_rng_.Uniform() < epsilon_) {
    a.index = static_cast<int>(explore_rng_.NextU64() % static_cast<uint64_t>(grid_.size()));
    a.source = "exploration";
    a.epsilon = epsilon_;
  } else {
    Eigen::Index best = 0;
    QValues(x, t).maxCoeff(&best);  // first maximum on ties
    a.index = static_cast<int>(best);
    a.source = "policy";
    a.epsilon = greedy ? 0.0 : epsilon_;
  }
  a.u = Eigen::VectorXd::Constant(1, grid_(a.index));
  return a;
}

void DqnAgent::Observe(const Transition& tr) {
  Check(tr, "transition");
  Store(tr);
}

void DqnAgent::Observe(std::span<const Transition> batch) {
  for (size_t i = 0; i < batch.size(); ++i)
    Check(batch[i], "transitions[" + std::to_string(i) + "]");
  for (const Transition& tr : batch) Store(tr);
}

void DqnAgent::Store(const Transition& tr) {
  // An applied action off the grid (e.g. a client's own exploration) counts as its nearest
  // grid action.
  const double lo = grid_(0), hi = grid_(grid_.size() - 1);
  const double last = static_cast<double>(grid_.size() - 1);
  const int index =
      static_cast<int>(std::lround(std::clamp((tr.u(0) - lo) / (hi - lo) * last, 0.0, last)));
  Push(Observation(tr.x, tr.t), index, Reward(tr), Observation(tr.x_next, tr.t + dt_));
  ++transitions_;
  epsilon_ = std::max(options_.epsilon_min, epsilon_ * options_.epsilon_decay);
  if (size_ >= options_.batch_size) TrainStep();
}

void DqnAgent::Push(const Eigen::VectorXd& obs, int action, double reward,
                    const Eigen::VectorXd& next) {
  const int64_t cap = options_.buffer_capacity;
  if (size_ < cap && head_ >= obs_.rows()) {
    // Grow by doubling up to the capacity (the ring only wraps once it is full).
    const Eigen::Index rows = std::min<int64_t>(cap, std::max<int64_t>(64, 2 * obs_.rows()));
    obs_.conservativeResize(rows, obs_dim_);
    next_obs_.conservativeResize(rows, obs_dim_);
    reward_.conservativeResize(rows);
    action_.resize(static_cast<size_t>(rows));
  }
  obs_.row(head_) = obs.transpose();
  next_obs_.row(head_) = next.transpose();
  action_[static_cast<size_t>(head_)] = action;
  reward_(head_) = reward;
  head_ = (head_ + 1) % cap;
  size_ = std::min(size_ + 1, cap);
}

void DqnAgent::TrainStep() {
  const Eigen::Index b = options_.batch_size;
  batch_rows_.resize(static_cast<size_t>(b));
  batch_obs_.resize(b, obs_dim_);
  batch_next_.resize(b, obs_dim_);
  // Uniform with replacement over the stored transitions.
  for (Eigen::Index i = 0; i < b; ++i) {
    const Eigen::Index row =
        static_cast<Eigen::Index>(sample_rng_.NextU64() % static_cast<uint64_t>(size_));
    batch_rows_[static_cast<size_t>(i)] = row;
    batch_obs_.row(i) = obs_.row(row);
    batch_next_.row(i) = next_obs_.row(row);
  }
  // Bootstrapped target r + γ·max_a' Q_target(s', a'); the tasks are continuing (episodes end
  // by a time limit, not a terminal state), so every transition bootstraps.
  const auto q_next = target_.Forward(batch_next_, Buffers(&target_ws_, target_));
  const auto q = online_.Forward(batch_obs_, &ws_);
  dq_.setZero(b, options_.actions);
  double loss = 0.0;
  for (Eigen::Index i = 0; i < b; ++i) {
    const Eigen::Index row = batch_rows_[static_cast<size_t>(i)];
    const int a = action_[static_cast<size_t>(row)];
    const double y = reward_(row) + options_.gamma * q_next.row(i).maxCoeff();
    const double e = q(i, a) - y;
    if (options_.loss == DqnLoss::kHuber) {
      const double ae = std::abs(e);
      loss += ae <= 1.0 ? 0.5 * e * e : ae - 0.5;
      dq_(i, a) = std::clamp(e, -1.0, 1.0) / static_cast<double>(b);
    } else {
      loss += e * e;
      dq_(i, a) = 2.0 * e / static_cast<double>(b);
    }
  }
  loss /= static_cast<double>(b);
  online_.Backward(batch_obs_, dq_, &ws_, &grads_);
  adam_.Step(grads_, &online_);
  loss_ = loss_ ? (1.0 - kLossAverage) * *loss_ + kLossAverage * loss : loss;
  if (adam_.steps() % options_.target_sync == 0) {
    target_ = online_;
    ++target_syncs_;
  }
}

DqnStats DqnAgent::stats() const {
  DqnStats s;
  s.transitions = transitions_;
  s.buffer_size = size_;
  s.gradient_steps = adam_.steps();
  s.target_syncs = target_syncs_;
  s.epsilon = epsilon_;
  s.loss = loss_;
  return s;
}

}  // namespace sindyrl
