#include "policy/ppo_trainer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

namespace sindyrl {
namespace {

constexpr double kLog2Pi = 1.8378770664093453;  // log(2π)
constexpr double kVarEpsilon = 1e-8;
constexpr double kMaxLogRatio = 20.0;  // ρ ≤ e^20: a finite loss however far the policy moved
constexpr double kScaledRewardClip = 10.0;  // VecNormalize's clip_reward

// The rows of m whose flag is 0.
Eigen::MatrixXd RowsWithout(const Eigen::MatrixXd& m, const std::vector<char>& flag) {
  Eigen::MatrixXd out(m.rows(), m.cols());
  Eigen::Index n = 0;
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    if (!flag[static_cast<size_t>(i)]) out.row(n++) = m.row(i);
  }
  return out.topRows(n);
}

Eigen::RowVectorXd DrawRow(const Eigen::MatrixXd& rows, Rng* rng) {
  const auto n = static_cast<double>(rows.rows());
  const auto r = std::min(static_cast<Eigen::Index>(rng->Uniform() * n), rows.rows() - 1);
  return rows.row(r);
}

double SquaredNorm(const MlpParameters& p) {
  double sq = 0.0;
  for (const DenseLayer& g : p) sq += g.w.squaredNorm() + g.b.squaredNorm();
  return sq;
}

void Scale(double s, MlpParameters* p) {
  for (DenseLayer& g : *p) {
    g.w *= s;
    g.b *= s;
  }
}

// The network's input: the observation through the policy's filter.
void Filter(const Policy& policy, const Eigen::MatrixXd& x, Eigen::MatrixXd* z) {
  *z = (x.rowwise() - policy.obs_mean()).array().rowwise() / policy.obs_std().array();
}

}  // namespace

Eigen::VectorXd Gae(const Eigen::VectorXd& rewards, const Eigen::VectorXd& values,
                    const std::vector<char>& terminal, double bootstrap, double gamma,
                    double lambda) {
  const Eigen::Index n = rewards.size();
  Eigen::VectorXd adv(n);
  double next_value = bootstrap, next_adv = 0.0;
  for (Eigen::Index k = n - 1; k >= 0; --k) {
    const double live = terminal[static_cast<size_t>(k)] ? 0.0 : 1.0;
    const double delta = rewards(k) + gamma * live * next_value - values(k);
    adv(k) = delta + gamma * lambda * live * next_adv;
    next_value = values(k);
    next_adv = adv(k);
  }
  return adv;
}

Eigen::VectorXd GaussianLogProb(const Policy& policy, const Eigen::MatrixXd& x,
                                const Eigen::MatrixXd& a, PolicyWorkspace* ws) {
  const Eigen::RowVectorXd sigma = policy.ActionStd();
  const Eigen::MatrixXd diff = (a - policy.Mean(x, ws)).array().rowwise() / sigma.array();
  const double norm = sigma.array().log().sum() + 0.5 * kLog2Pi * static_cast<double>(sigma.size());
  return (-0.5 * diff.rowwise().squaredNorm()).array() - norm;
}

double PpoLoss(const Policy& policy, const Mlp& value_net, const PpoOptions& options,
               const PpoSamples& s, PpoGradients* grads, PpoWorkspace* ws) {
  const Eigen::Index m = s.x.rows();
  const double inv_m = 1.0 / static_cast<double>(m);
  const Eigen::RowVectorXd sigma = policy.ActionStd();
  const Eigen::MatrixXd mean = policy.Mean(s.x, &ws->policy);
  const Eigen::MatrixXd diff = (s.a - mean).array().rowwise() / sigma.array();
  const double norm = sigma.array().log().sum() + 0.5 * kLog2Pi * static_cast<double>(sigma.size());
  // The clipped surrogate: d(loss)/d(log π) is −ρA/m where the unclipped term is the minimum.
  double policy_loss = 0.0;
  Eigen::VectorXd g_logp(m);
  for (Eigen::Index i = 0; i < m; ++i) {
    const double logp = -0.5 * diff.row(i).squaredNorm() - norm;
    const double log_ratio = logp - s.logp_old(i);
    const double ratio = std::exp(std::min(log_ratio, kMaxLogRatio));
    const double a = s.advantage(i);
    const double unclipped = ratio * a;
    const double clipped = std::clamp(ratio, 1.0 - options.clip, 1.0 + options.clip) * a;
    policy_loss -= std::min(unclipped, clipped) * inv_m;
    const bool live = unclipped <= clipped && log_ratio < kMaxLogRatio;
    g_logp(i) = live ? -unclipped * inv_m : 0.0;
  }
  // ∂log π/∂μ = (a − μ)/σ², ∂log π/∂log_std = ((a − μ)/σ)² − 1; ∂H/∂log_std = 1.
  const Eigen::MatrixXd dmean = (diff.array().colwise() * g_logp.array()).rowwise() / sigma.array();
  grads->log_std =
      (g_logp.transpose() * (diff.array().square() - 1.0).matrix()).array() - options.entropy_coef;
  policy.MeanBackward(dmean, &ws->policy, &grads->policy);
  const double entropy = norm + 0.5 * static_cast<double>(sigma.size());
  // The value loss, PPO2's clip around the old prediction (0: none).
  Filter(policy, s.x, &ws->z);
  const Eigen::VectorXd v = value_net.Forward(ws->z, &ws->value).col(0);
  double value_loss = 0.0;
  Eigen::MatrixXd dv(m, 1);
  for (Eigen::Index i = 0; i < m; ++i) {
    const double err = v(i) - s.value_target(i);
    double err_sq = err * err;
    bool use = true;
    if (options.value_clip > 0) {
      const double vc = s.value_old(i) +
                        std::clamp(v(i) - s.value_old(i), -options.value_clip, options.value_clip);
      const double errc = vc - s.value_target(i);
      if (errc * errc > err_sq) {
        err_sq = errc * errc;
        use = false;  // the clipped branch: constant in V
      }
    }
    value_loss += 0.5 * err_sq * inv_m;
    dv(i, 0) = use ? options.value_coef * err * inv_m : 0.0;
  }
  value_net.Backward(ws->z, dv, &ws->value, &grads->value);
  return policy_loss + options.value_coef * value_loss - options.entropy_coef * entropy;
}

void RunningMoments::Update(const Eigen::MatrixXd& rows) {
  const auto n = static_cast<double>(rows.rows());
  if (n == 0) return;
  const Eigen::RowVectorXd batch_mean = rows.colwise().mean();
  const Eigen::RowVectorXd batch_var =
      (rows.rowwise() - batch_mean).array().square().colwise().sum() / n;
  if (!batch_mean.allFinite() || !batch_var.allFinite()) return;  // an overflow: skipped
  if (count == 0) {
    mean = batch_mean;
    var = batch_var;
    count = n;
    return;
  }
  const double total = count + n;
  const Eigen::RowVectorXd delta = batch_mean - mean;
  mean += delta * (n / total);
  var = (var * count + batch_var * n + delta.cwiseAbs2() * (count * n / total)) / total;
  count = total;
}

PpoTrainer::PpoTrainer(const PolicyTrainerOptions& options, int state_dim,
                       const Eigen::VectorXd& u_low, const Eigen::VectorXd& u_high)
    : options_(options.ppo),
      length_(options.rollout_length),
      rows_((options.ppo.batch + options.rollout_length - 1) / options.rollout_length),
      integrator_(options.integrator) {
  Rng init(options.seed);
  policy_ = Policy(state_dim, u_low, u_high, options.policy, &init);
  std::vector<int> sizes{state_dim};
  sizes.insert(sizes.end(), options_.value_hidden.begin(), options_.value_hidden.end());
  sizes.push_back(1);
  value_ = Mlp(sizes, WeightInit::kXavierUniform, &init, Activation::kTanh);
  AdamOptions adam;
  adam.lr = options_.learning_rate;
  policy_adam_ = Adam(policy_.net(), adam);
  value_adam_ = Adam(value_, adam);
  log_std_m_ = Eigen::RowVectorXd::Zero(policy_.action_dim());
  log_std_v_ = log_std_m_;
}

void PpoTrainer::Load(const Policy& policy, const Mlp* value) {
  policy_ = policy;
  if (value && value->sizes() == value_.sizes()) value_ = *value;
  policy_adam_ = Adam(policy_.net(), policy_adam_.options());
  value_adam_ = Adam(value_, value_adam_.options());
  log_std_m_.setZero();
  log_std_v_.setZero();
  log_std_steps_ = 0;
}

double PpoTrainer::Collect(const DynamicsModel& model, const ControlProblem& problem,
                           const Eigen::MatrixXd& starts, Rng* rng, int64_t* diverged) {
  const int n = rows_, nx = policy_.state_dim(), nu = policy_.action_dim();
  const Eigen::Index total = static_cast<Eigen::Index>(length_) * n;
  x_.resize(total, nx);
  a_.resize(total, nu);
  reward_.resize(total);
  terminal_.assign(static_cast<size_t>(total), 0);
  diverging_.assign(static_cast<size_t>(total), 0);
  std::vector<int> episode_start(static_cast<size_t>(n), 0);
  const auto end_diverged = [&](int r, int k) {  // the row's episode ended non-finite at k
    for (int j = episode_start[static_cast<size_t>(r)]; j < k; ++j) {
      diverging_[static_cast<size_t>(j * n + r)] = 1;
    }
    episode_start[static_cast<size_t>(r)] = k;
    ++*diverged;
  };
  const Eigen::RowVectorXd sigma = policy_.ActionStd();
  Eigen::MatrixXd x(n, nx), sample(n, nu), u, next, one_u;
  for (int r = 0; r < n; ++r) x.row(r) = DrawRow(starts, rng);
  Eigen::VectorXd cost(n);
  PolicyWorkspace one;
  for (int k = 0; k < length_; ++k) {
    const double t = k * problem.dt;
    sample = policy_.Mean(x, &ws_.policy);
    for (int r = 0; r < n; ++r) {
      for (int j = 0; j < nu; ++j) sample(r, j) += sigma(j) * rng->Normal();
    }
    u = sample;
    ClipActions(policy_.u_low(), policy_.u_high(), &u);
    cost.setZero();
    problem.cost.Accumulate(x, u, t, &cost);
    for (int r = 0; r < n; ++r) {
      if (std::isfinite(cost(r)) && x.row(r).allFinite()) continue;
      // The episode ended at the previous step (its state is not finite): restart the row.
      if (k > 0) terminal_[static_cast<size_t>((k - 1) * n + r)] = 1;
      end_diverged(r, k);
      x.row(r) = DrawRow(starts, rng);
      const Eigen::MatrixXd xr = x.row(r);
      sample.row(r) = policy_.Mean(xr, &one);
      for (int j = 0; j < nu; ++j) sample(r, j) += sigma(j) * rng->Normal();
      one_u = sample.row(r);
      ClipActions(policy_.u_low(), policy_.u_high(), &one_u);
      u.row(r) = one_u;
      cost(r) = problem.cost.Evaluate(xr.row(0).transpose(), one_u.row(0).transpose(), t);
      if (!std::isfinite(cost(r))) {
        throw Error(ErrorCode::kInvalidArgument, "a start state's cost is not finite");
      }
    }
    x_.middleRows(static_cast<Eigen::Index>(k) * n, n) = x;
    a_.middleRows(static_cast<Eigen::Index>(k) * n, n) = sample;
    reward_.segment(static_cast<Eigen::Index>(k) * n, n) = -cost;
    StepBatch(model, problem, integrator_, x, u, t, &next, &scratch_);
    x.swap(next);
  }
  for (int r = 0; r < n; ++r) {
    if (x.row(r).allFinite()) continue;
    terminal_[static_cast<size_t>((length_ - 1) * n + r)] = 1;
    end_diverged(r, length_);
  }
  x_last_ = x;
  return reward_.sum() / static_cast<double>(n);
}

double PpoTrainer::value_scale() const {
  if (!options_.scale_rewards || return_stats_.count == 0) return 1.0;
  return std::sqrt(return_stats_.var(0) + kVarEpsilon);
}

void PpoTrainer::Prepare() {
  const int n = rows_;
  const Eigen::Index total = x_.rows();
  if (options_.normalize_observations) {
    // Not from episodes that diverged: their blow-up is the model's, not the system's.
    obs_stats_.Update(RowsWithout(x_, diverging_));
    policy_.SetObservationFilter(obs_stats_.mean, (obs_stats_.var.array() + kVarEpsilon).sqrt());
  }
  // Old log-probs and values under the updated filter, so the first epoch starts at ρ = 1.
  samples_.x = x_;
  samples_.a = a_;
  samples_.logp_old = GaussianLogProb(policy_, x_, a_, &ws_.policy);
  Filter(policy_, x_, &ws_.z);
  samples_.value_old = value_.Forward(ws_.z, &ws_.value).col(0);
  Filter(policy_, x_last_, &ws_.z);
  Eigen::VectorXd bootstrap = value_.Forward(ws_.z, &ws_.value).col(0);
  Eigen::VectorXd reward = reward_;
  if (options_.scale_rewards) {
    // The running std of the discounted return (PPO2's VecNormalize), reset at episode ends.
    Eigen::MatrixXd returns(total, 1);
    Eigen::VectorXd acc = Eigen::VectorXd::Zero(n);
    for (Eigen::Index i = 0; i < total; ++i) {
      const Eigen::Index r = i % n;
      acc(r) = options_.gamma * acc(r) + reward_(i);
      returns(i, 0) = acc(r);
      if (terminal_[static_cast<size_t>(i)]) acc(r) = 0.0;
    }
    return_stats_.Update(RowsWithout(returns, diverging_));
    if (return_stats_.count > 0) {
      reward = (reward / std::sqrt(return_stats_.var(0) + kVarEpsilon))
                   .cwiseMax(-kScaledRewardClip)
                   .cwiseMin(kScaledRewardClip);
    }
  }
  samples_.advantage.resize(total);
  Eigen::VectorXd rr(length_), vr(length_);
  std::vector<char> tr(static_cast<size_t>(length_));
  for (int r = 0; r < n; ++r) {
    for (int k = 0; k < length_; ++k) {
      const Eigen::Index i = static_cast<Eigen::Index>(k) * n + r;
      rr(k) = reward(i);
      vr(k) = samples_.value_old(i);
      tr[static_cast<size_t>(k)] = terminal_[static_cast<size_t>(i)];
    }
    const double boot = x_last_.row(r).allFinite() ? bootstrap(r) : 0.0;
    const Eigen::VectorXd adv = Gae(rr, vr, tr, boot, options_.gamma, options_.lambda);
    for (int k = 0; k < length_; ++k) {
      samples_.advantage(static_cast<Eigen::Index>(k) * n + r) = adv(k);
    }
  }
  samples_.value_target = samples_.advantage + samples_.value_old;
}

void PpoTrainer::Step(PpoGradients* g) {
  const double norm =
      std::sqrt(SquaredNorm(g->policy) + SquaredNorm(g->value) + g->log_std.squaredNorm());
  if (!std::isfinite(norm)) return;  // a non-finite gradient would poison Adam's moments
  if (options_.grad_clip > 0 && norm > options_.grad_clip) {
    const double s = options_.grad_clip / norm;
    Scale(s, &g->policy);
    Scale(s, &g->value);
    g->log_std *= s;
  }
  policy_adam_.Step(g->policy, policy_.mutable_net());
  value_adam_.Step(g->value, &value_);
  // Adam on the log-std, as the networks' (PyTorch's form).
  const AdamOptions& o = policy_adam_.options();
  ++log_std_steps_;
  const auto t = static_cast<double>(log_std_steps_);
  log_std_m_ = o.beta1 * log_std_m_ + (1.0 - o.beta1) * g->log_std;
  log_std_v_ = o.beta2 * log_std_v_ + (1.0 - o.beta2) * g->log_std.cwiseAbs2();
  const double step = o.lr / (1.0 - std::pow(o.beta1, t));
  const double root_bc2 = std::sqrt(1.0 - std::pow(o.beta2, t));
  policy_.mutable_log_std()->array() -=
      step * log_std_m_.array() / (log_std_v_.array().sqrt() / root_bc2 + o.epsilon);
}

void PpoTrainer::Optimize(Rng* rng) {
  const Eigen::Index total = samples_.x.rows();
  std::vector<Eigen::Index> order(static_cast<size_t>(total));
  for (int epoch = 0; epoch < options_.epochs; ++epoch) {
    std::iota(order.begin(), order.end(), Eigen::Index{0});
    for (Eigen::Index i = total - 1; i > 0; --i) {  // Fisher–Yates with the trainer's rng
      const auto j =
          std::min(static_cast<Eigen::Index>(rng->Uniform() * static_cast<double>(i + 1)), i);
      std::swap(order[static_cast<size_t>(i)], order[static_cast<size_t>(j)]);
    }
    for (Eigen::Index start = 0; start < total; start += options_.minibatch) {
      const Eigen::Index m = std::min<Eigen::Index>(options_.minibatch, total - start);
      PpoSamples& mb = minibatch_;
      mb.x.resize(m, samples_.x.cols());
      mb.a.resize(m, samples_.a.cols());
      mb.logp_old.resize(m);
      mb.value_old.resize(m);
      mb.advantage.resize(m);
      mb.value_target.resize(m);
      for (Eigen::Index i = 0; i < m; ++i) {
        const Eigen::Index s = order[static_cast<size_t>(start + i)];
        mb.x.row(i) = samples_.x.row(s);
        mb.a.row(i) = samples_.a.row(s);
        mb.logp_old(i) = samples_.logp_old(s);
        mb.value_old(i) = samples_.value_old(s);
        mb.advantage(i) = samples_.advantage(s);
        mb.value_target(i) = samples_.value_target(s);
      }
      // Advantages normalized per minibatch (as Stable-Baselines3 does).
      if (m > 1) {
        const double mean = mb.advantage.mean();
        const double sd = std::sqrt((mb.advantage.array() - mean).square().mean());
        mb.advantage = (mb.advantage.array() - mean) / (sd + kVarEpsilon);
      }
      PpoLoss(policy_, value_, options_, mb, &grads_, &ws_);
      Step(&grads_);
    }
  }
}

TrainResult PpoTrainer::Train(const DynamicsModel& model, const ControlProblem& problem,
                              const Eigen::MatrixXd& start_states, int64_t steps, Rng* rng) {
  if (start_states.rows() < 1) throw Error(ErrorCode::kNotReady, "no start states to train from");
  if (start_states.cols() != policy_.state_dim()) {
    throw Error(ErrorCode::kInternal, "the start states do not fit the policy");
  }
  const auto start = std::chrono::steady_clock::now();
  const int64_t per_iteration = static_cast<int64_t>(rows_) * length_;
  const int64_t iterations = std::max<int64_t>(1, (steps + per_iteration - 1) / per_iteration);
  TrainResult result;
  result.history.reserve(static_cast<size_t>(iterations));
  for (int64_t it = 0; it < iterations; ++it) {
    const double ret = Collect(model, problem, start_states, rng, &result.diverged);
    Prepare();
    Optimize(rng);
    result.history.push_back(ret);
    result.surrogate_return = ret;
  }
  result.iterations = iterations;
  result.surrogate_steps = iterations * per_iteration;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace sindyrl
