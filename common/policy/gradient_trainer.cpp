#include "policy/gradient_trainer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "control/linearize.hpp"

namespace sindyrl {
namespace {

bool AllFinite(const Eigen::MatrixXd& m) { return m.allFinite(); }

// Scales every gradient so their global 2-norm is at most max_norm (0: no cap).
void ClipGlobalNorm(double max_norm, MlpParameters* grads) {
  if (max_norm <= 0) return;
  double sq = 0.0;
  for (const DenseLayer& g : *grads) sq += g.w.squaredNorm() + g.b.squaredNorm();
  const double norm = std::sqrt(sq);
  if (norm <= max_norm) return;
  for (DenseLayer& g : *grads) {
    g.w *= max_norm / norm;
    g.b *= max_norm / norm;
  }
}

// Row index r of `rows` drawn uniformly from 0..n−1, for each of `count` rows.
Eigen::MatrixXd DrawRows(const Eigen::MatrixXd& rows, int count, Rng* rng) {
  Eigen::MatrixXd out(count, rows.cols());
  const auto n = static_cast<double>(rows.rows());
  for (int i = 0; i < count; ++i) {
    const auto r = std::min(static_cast<Eigen::Index>(rng->Uniform() * n), rows.rows() - 1);
    out.row(i) = rows.row(r);
  }
  return out;
}

}  // namespace

GradientTrainer::GradientTrainer(const PolicyTrainerOptions& options, int state_dim,
                                 const Eigen::VectorXd& u_low, const Eigen::VectorXd& u_high)
    : options_(options.gradient), integrator_(options.integrator) {
  Rng init(options.seed);
  policy_ = Policy(state_dim, u_low, u_high, options.policy, &init);
  AdamOptions adam;
  adam.lr = options_.learning_rate;
  adam_ = Adam(policy_.net(), adam);
}

void GradientTrainer::Load(const Policy& policy, const Mlp* /*value*/) {
  policy_ = policy;
  adam_ = Adam(policy_.net(), adam_.options());
}

double GradientTrainer::Forward(const DynamicsModel& model, const ControlProblem& problem,
                                const Eigen::MatrixXd& x0) {
  const int h = options_.horizon;
  const Eigen::Index n = x0.rows();
  const int nx = policy_.state_dim(), nu = policy_.action_dim();
  x_.resize(h);
  mean_.resize(h);
  lx_.resize(h);
  lu_.resize(h);
  a_.resize(static_cast<size_t>(h * n));
  b_.resize(static_cast<size_t>(h * n));
  alive_.assign(static_cast<size_t>(n), 1);
  Eigen::VectorXd ret = Eigen::VectorXd::Zero(n);
  Eigen::MatrixXd x = x0, u;
  CostDerivatives cd;
  double discount = 1.0;
  for (int k = 0; k < h; ++k) {
    const double t = k * problem.dt;
    x_[k] = x;
    mean_[k] = policy_.Mean(x, &ws_);
    u = mean_[k];
    ClipActions(policy_.u_low(), policy_.u_high(), &u);
    lx_[k].setZero(n, nx);
    lu_[k].setZero(n, nu);
    for (Eigen::Index r = 0; r < n; ++r) {
      const size_t i = static_cast<size_t>(k * n + r);
      if (alive_[static_cast<size_t>(r)]) {
        const Eigen::VectorXd xr = x.row(r).transpose(), ur = u.row(r).transpose();
        StepLinearization lin = LinearizeStep(model, problem, integrator_, xr, ur, t);
        problem.cost.Derivatives(xr, ur, t, &cd);
        const bool finite = lin.x_next.allFinite() && AllFinite(lin.a) && AllFinite(lin.b) &&
                            std::isfinite(cd.value) && cd.lx.allFinite() && cd.lu.allFinite();
        if (finite) {
          ret(r) -= discount * cd.value;
          lx_[k].row(r) = discount * cd.lx.transpose();
          lu_[k].row(r) = discount * cd.lu.transpose();
          a_[i] = std::move(lin.a);
          b_[i] = std::move(lin.b);
          x.row(r) = lin.x_next.transpose();
          continue;
        }
        alive_[static_cast<size_t>(r)] = 0;
      }
      // A diverged row keeps its last finite state and contributes nothing (see Backward).
      a_[i].setZero(nx, nx);
      b_[i].setZero(nx, nu);
    }
    discount *= options_.gamma;
  }
  double total = 0.0;
  Eigen::Index finite_rows = 0;
  for (Eigen::Index r = 0; r < n; ++r) {
    if (!alive_[static_cast<size_t>(r)]) continue;
    total += ret(r);
    ++finite_rows;
  }
  return finite_rows ? total / static_cast<double>(finite_rows)
                     : -std::numeric_limits<double>::infinity();
}

void GradientTrainer::Backward() {
  const int h = options_.horizon;
  const Eigen::Index n = x_[0].rows();
  const int nx = policy_.state_dim(), nu = policy_.action_dim();
  Eigen::MatrixXd lambda = Eigen::MatrixXd::Zero(n, nx);  // ∂J/∂x_{k+1} per row
  Eigen::MatrixXd gu(n, nu), gx(n, nx), dx;
  bool first = true;
  for (int k = h - 1; k >= 0; --k) {
    for (Eigen::Index r = 0; r < n; ++r) {
      const size_t i = static_cast<size_t>(k * n + r);
      if (!alive_[static_cast<size_t>(r)]) {
        gu.row(r).setZero();
        gx.row(r).setZero();
        continue;
      }
      const Eigen::VectorXd lam = lambda.row(r).transpose();
      gu.row(r) = lu_[k].row(r) + (b_[i].transpose() * lam).transpose();
      gx.row(r) = lx_[k].row(r) + (a_[i].transpose() * lam).transpose();
      // The clip's derivative: 0 where the mean lies outside the bounds.
      for (int j = 0; j < nu; ++j) {
        const double m = mean_[k](r, j);
        if (!(m > policy_.u_low()(j) && m < policy_.u_high()(j))) gu(r, j) = 0.0;
      }
    }
    policy_.Mean(x_[k], &ws_);  // recomputed: the network keeps one step's activations
    policy_.MeanBackward(gu, &ws_, first ? &grads_ : &step_grads_, &dx);
    if (!first) {
      for (size_t l = 0; l < grads_.size(); ++l) {
        grads_[l].w += step_grads_[l].w;
        grads_[l].b += step_grads_[l].b;
      }
    }
    first = false;
    lambda = gx + dx;
  }
  const double scale = 1.0 / static_cast<double>(n);  // J is the batch's mean
  for (DenseLayer& g : grads_) {
    g.w *= scale;
    g.b *= scale;
  }
}

double GradientTrainer::Gradient(const DynamicsModel& model, const ControlProblem& problem,
                                 const Eigen::MatrixXd& x0, MlpParameters* grads,
                                 int64_t* diverged) {
  if (x0.rows() < 1 || x0.cols() != policy_.state_dim()) {
    throw Error(ErrorCode::kInternal, "the start states do not fit the policy");
  }
  const double ret = Forward(model, problem, x0);
  for (char alive : alive_) *diverged += alive ? 0 : 1;
  if (!std::isfinite(ret)) return ret;  // nothing to learn from
  Backward();
  *grads = grads_;
  return ret;
}

double GradientTrainer::Update(const DynamicsModel& model, const ControlProblem& problem,
                               const Eigen::MatrixXd& x0, int64_t* diverged) {
  if (x0.rows() < 1 || x0.cols() != policy_.state_dim()) {
    throw Error(ErrorCode::kInternal, "the start states do not fit the policy");
  }
  const double ret = Forward(model, problem, x0);
  for (char alive : alive_) *diverged += alive ? 0 : 1;
  if (!std::isfinite(ret)) return ret;  // nothing to learn from
  Backward();
  ClipGlobalNorm(options_.grad_clip, &grads_);
  adam_.Step(grads_, policy_.mutable_net());
  return ret;
}

TrainResult GradientTrainer::Train(const DynamicsModel& model, const ControlProblem& problem,
                                   const Eigen::MatrixXd& start_states, int64_t steps, Rng* rng) {
  if (start_states.rows() < 1) throw Error(ErrorCode::kNotReady, "no start states to train from");
  const auto start = std::chrono::steady_clock::now();
  const int64_t per_iteration = static_cast<int64_t>(options_.batch) * options_.horizon;
  const int64_t iterations = std::max<int64_t>(1, (steps + per_iteration - 1) / per_iteration);
  TrainResult result;
  result.history.reserve(static_cast<size_t>(iterations));
  for (int64_t it = 0; it < iterations; ++it) {
    const Eigen::MatrixXd x0 = DrawRows(start_states, options_.batch, rng);
    const double ret = Update(model, problem, x0, &result.diverged);
    result.history.push_back(ret);
    result.surrogate_return = ret;
  }
  result.iterations = iterations;
  result.surrogate_steps = iterations * per_iteration;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace sindyrl
