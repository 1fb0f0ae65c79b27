#include "policy/policy.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <utility>

namespace sindyrl {

Issue PolicyOptions::Validate() const {
  if (hidden.size() > 8) return FieldIssue{"hidden", "must have at most 8 layers"};
  for (size_t i = 0; i < hidden.size(); ++i) {
    if (hidden[i] < 1 || hidden[i] > 1024) {
      return FieldIssue{"hidden[" + std::to_string(i) + "]", IntegerRange(1, 1024)};
    }
  }
  if (!(initial_log_std >= -10 && initial_log_std <= 5)) {
    return FieldIssue{"initial_log_std", "must be a number from -10 to 5"};
  }
  if (!(output_scale > 0 && output_scale <= 10)) {
    return FieldIssue{"output_scale", "must be a number in (0, 10]"};
  }
  return std::nullopt;
}

Policy::Policy(int state_dim, const Eigen::VectorXd& u_low, const Eigen::VectorXd& u_high,
               const PolicyOptions& options, Rng* rng) {
  if (state_dim < 1 || u_low.size() < 1 || u_low.size() != u_high.size()) {
    throw Error(ErrorCode::kInternal, "a policy needs states, actions and their bounds");
  }
  const auto nu = static_cast<int>(u_low.size());
  std::vector<int> sizes{state_dim};
  sizes.insert(sizes.end(), options.hidden.begin(), options.hidden.end());
  sizes.push_back(nu);
  net_ = Mlp(sizes, WeightInit::kXavierUniform, rng, options.activation);
  net_.mutable_layers()->back().w *= options.output_scale;
  SetBounds(u_low, u_high);
  log_std_ = Eigen::RowVectorXd::Constant(nu, options.initial_log_std);
  obs_mean_ = Eigen::RowVectorXd::Zero(state_dim);
  obs_std_ = Eigen::RowVectorXd::Ones(state_dim);
}

Policy::Policy(Mlp net, const Eigen::VectorXd& u_low, const Eigen::VectorXd& u_high,
               Eigen::RowVectorXd log_std, const Eigen::RowVectorXd& obs_mean,
               const Eigen::RowVectorXd& obs_std)
    : net_(std::move(net)), log_std_(std::move(log_std)) {
  if (net_.num_layers() < 1 || u_low.size() != net_.output_dim() ||
      u_high.size() != net_.output_dim() || log_std_.size() != net_.output_dim()) {
    throw Error(ErrorCode::kInternal, "a policy's bounds and log-std must match its actions");
  }
  SetBounds(u_low, u_high);
  SetObservationFilter(obs_mean, obs_std);
}

void Policy::SetBounds(const Eigen::VectorXd& u_low, const Eigen::VectorXd& u_high) {
  u_low_ = u_low;
  u_high_ = u_high;
  const auto nu = static_cast<int>(u_low.size());
  centre_.resize(nu);
  half_.resize(nu);
  for (int j = 0; j < nu; ++j) {
    const bool finite = std::isfinite(u_low(j)) && std::isfinite(u_high(j));
    centre_(j) = finite ? 0.5 * (u_low(j) + u_high(j)) : 0.0;
    half_(j) = finite && u_high(j) > u_low(j) ? 0.5 * (u_high(j) - u_low(j)) : 1.0;
  }
}

void Policy::SetObservationFilter(const Eigen::RowVectorXd& mean, const Eigen::RowVectorXd& std) {
  if (mean.size() != state_dim() || std.size() != state_dim() || !(std.array() > 0).all()) {
    throw Error(ErrorCode::kInternal, "an observation filter must match the states, std > 0");
  }
  obs_mean_ = mean;
  obs_std_ = std;
}

Eigen::Block<Eigen::MatrixXd> Policy::Mean(const Eigen::MatrixXd& x, PolicyWorkspace* ws) const {
  const Eigen::Index n = x.rows();
  ws->z = (x.rowwise() - obs_mean_).array().rowwise() / obs_std_.array();
  const auto y = net_.Forward(ws->z, &ws->net);
  if (ws->mean.rows() < n || ws->mean.cols() != action_dim()) ws->mean.resize(n, action_dim());
  auto mean = ws->mean.topRows(n);
  mean = (y.array().rowwise() * half_.array()).rowwise() + centre_.array();
  return mean;
}

void Policy::MeanBackward(const Eigen::MatrixXd& dmean, PolicyWorkspace* ws, MlpParameters* grads,
                          Eigen::MatrixXd* dx) const {
  const Eigen::MatrixXd dy = dmean.array().rowwise() * half_.array();
  net_.Backward(ws->z, dy, &ws->net, grads, dx ? &ws->dz : nullptr);
  if (dx) *dx = ws->dz.array().rowwise() / obs_std_.array();
}

void Policy::Act(const Eigen::MatrixXd& x, Eigen::MatrixXd* u, PolicyWorkspace* ws) const {
  *u = Mean(x, ws);
  ClipActions(u_low_, u_high_, u);
}

void Policy::ActInto(const double* x, double* u, PolicyScratch* s) const {
  const int nx = state_dim(), nu = action_dim();
  if (s->z.rows() != 1 || s->z.cols() != nx) s->z.resize(1, nx);
  for (int j = 0; j < nx; ++j) s->z(0, j) = (x[j] - obs_mean_(j)) / obs_std_(j);
  if (s->a.size() < net_.layers().size()) s->a.resize(net_.layers().size());
  // The one-row batch's own forward pass, not a row-vector copy of it: Eigen picks its kernels
  // by the runtime shape (a one-row block's tanh takes libm's exp, a contiguous row vector's the
  // vectorised one, and the products sum in other orders), so only this gives the same bits.
  const auto y = net_.Forward(s->z, std::span<Eigen::MatrixXd>(s->a));
  for (int j = 0; j < nu; ++j) {
    const double mean = y(0, j) * half_(j) + centre_(j);
    u[j] = std::min(std::max(mean, u_low_(j)), u_high_(j));  // ClipActions' order
  }
}

Eigen::VectorXd Policy::Act(const Eigen::VectorXd& x) const {
  if (x.size() != state_dim()) {
    throw Error(ErrorCode::kInternal, "Policy::Act: wrong state size");
  }
  // Per thread: the daemon's workers act for many sessions at once.
  thread_local PolicyScratch scratch;
  Eigen::VectorXd u(action_dim());
  ActInto(x.data(), u.data(), &scratch);
  return u;
}

Eigen::RowVectorXd Policy::ActionStd() const {
  return (half_.array() * log_std_.array().exp()).matrix();
}

void ClipActions(const Eigen::VectorXd& low, const Eigen::VectorXd& high, Eigen::MatrixXd* u) {
  for (Eigen::Index j = 0; j < u->cols(); ++j) {
    u->col(j) = u->col(j).cwiseMax(low(j)).cwiseMin(high(j));
  }
}

void StepBatch(const DynamicsModel& model, const ControlProblem& problem, Integrator integrator,
               const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
               Eigen::MatrixXd* x_next, StepScratch* s) {
  const double dt = problem.dt;
  if (model.time() == ModelTime::kDiscrete) {
    model.Derivative(x, u, t, x_next, &s->model);
  } else if (integrator == Integrator::kEuler) {
    model.Derivative(x, u, t, &s->k1, &s->model);
    *x_next = x + dt * s->k1;
  } else {
    // Classical RK4 with u held, the stages at t, t + dt/2, t + dt/2, t + dt (as Rollout).
    model.Derivative(x, u, t, &s->k1, &s->model);
    s->stage = x + 0.5 * dt * s->k1;
    model.Derivative(s->stage, u, t + 0.5 * dt, &s->k2, &s->model);
    s->stage = x + 0.5 * dt * s->k2;
    model.Derivative(s->stage, u, t + 0.5 * dt, &s->k3, &s->model);
    s->stage = x + dt * s->k3;
    model.Derivative(s->stage, u, t + dt, &s->k4, &s->model);
    *x_next = x + (dt / 6.0) * (s->k1 + 2.0 * s->k2 + 2.0 * s->k3 + s->k4);
  }
  ProjectAngles(problem.angles, x_next);
}

double EvaluatePolicy(const Policy& policy, const DynamicsModel& model,
                      const ControlProblem& problem, Integrator integrator,
                      const Eigen::MatrixXd& starts, int length) {
  PolicyWorkspace ws;
  return EvaluateActor([&](const Eigen::MatrixXd& x, Eigen::MatrixXd* u) { policy.Act(x, u, &ws); },
                       model, problem, integrator, starts, length);
}

double EvaluateActor(const BatchActor& act, const DynamicsModel& model,
                     const ControlProblem& problem, Integrator integrator,
                     const Eigen::MatrixXd& starts, int length) {
  const Eigen::Index n = starts.rows();
  if (n == 0) return 0.0;
  StepScratch scratch;
  Eigen::MatrixXd x = starts, u, next;
  Eigen::VectorXd cost = Eigen::VectorXd::Zero(n);
  for (int k = 0; k < length; ++k) {
    act(x, &u);
    problem.cost.Accumulate(x, u, k * problem.dt, &cost);
    StepBatch(model, problem, integrator, x, u, k * problem.dt, &next, &scratch);
    x = next;
  }
  // A non-finite state makes its later costs non-finite; report it as −∞, not NaN.
  double total = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(cost(i))) return -std::numeric_limits<double>::infinity();
    total += cost(i);
  }
  return -total / static_cast<double>(n);
}

}  // namespace sindyrl
