#include "planner/ilqr.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "control/linearize.hpp"
#include "core/error.hpp"
#include "planner/rollout_internal.hpp"

namespace sindyrl {
namespace {

constexpr int kBoxQpIterations = 100;
constexpr double kArmijo = 0.1;     // the box QP's sufficient decrease
constexpr double kBacktrack = 0.6;  // and its step's shrink factor
constexpr double kBoxQpMinStep = 1e-12;

Eigen::VectorXd Clip(const Eigen::VectorXd& x, const Eigen::VectorXd& lo,
                     const Eigen::VectorXd& hi) {
  return x.cwiseMax(lo).cwiseMin(hi);
}

// An action is clamped when it sits on a bound and the gradient pushes it outward.
std::vector<bool> FreeSet(const Eigen::VectorXd& x, const Eigen::VectorXd& grad,
                          const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  std::vector<bool> free(static_cast<size_t>(x.size()));
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const bool clamped = (x(i) <= lower(i) && grad(i) > 0) || (x(i) >= upper(i) && grad(i) < 0);
    free[static_cast<size_t>(i)] = !clamped;
  }
  return free;
}

std::vector<Eigen::Index> Indices(const std::vector<bool>& free) {
  std::vector<Eigen::Index> out;
  for (size_t i = 0; i < free.size(); ++i) {
    if (free[i]) out.push_back(static_cast<Eigen::Index>(i));
  }
  return out;
}

Eigen::MatrixXd Sub(const Eigen::MatrixXd& m, const std::vector<Eigen::Index>& rows) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), m.cols());
  for (size_t i = 0; i < rows.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = m.row(rows[i]);
  return out;
}

Eigen::MatrixXd SubSquare(const Eigen::MatrixXd& m, const std::vector<Eigen::Index>& idx) {
  const auto n = static_cast<Eigen::Index>(idx.size());
  Eigen::MatrixXd out(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      out(i, j) = m(idx[static_cast<size_t>(i)], idx[static_cast<size_t>(j)]);
    }
  }
  return out;
}

// x_{k+1} of every row, as the rollouts' generic path steps it (planner/rollout.cpp,
// GenericRows::Step), the angle pairs projected.
class BatchStepper {
 public:
  BatchStepper(const DynamicsModel& model, const ControlProblem& problem, Integrator integrator)
      : model_(model), problem_(problem), integrator_(integrator) {}

  void Step(const Eigen::MatrixXd& u, double t, Eigen::MatrixXd* x) {
    const double dt = problem_.dt;
    if (model_.time() == ModelTime::kDiscrete) {
      model_.Derivative(*x, u, t, &k4_, &scratch_);
      *x = k4_;
    } else if (integrator_ == Integrator::kEuler) {
      model_.Derivative(*x, u, t, &k4_, &scratch_);
      *x += dt * k4_;
    } else {
      saved_ = *x;
      model_.Derivative(saved_, u, t, &k1_, &scratch_);
      *x = saved_ + 0.5 * dt * k1_;
      model_.Derivative(*x, u, t + 0.5 * dt, &k2_, &scratch_);
      *x = saved_ + 0.5 * dt * k2_;
      model_.Derivative(*x, u, t + 0.5 * dt, &k3_, &scratch_);
      *x = saved_ + dt * k3_;
      model_.Derivative(*x, u, t + dt, &k4_, &scratch_);
      *x = saved_ + (dt / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
    }
    ProjectAngles(problem_.angles, x);
  }

 private:
  const DynamicsModel& model_;
  const ControlProblem& problem_;
  Integrator integrator_;
  Eigen::MatrixXd saved_, k1_, k2_, k3_, k4_;
  ModelScratch scratch_;
};

class Ilqr final : public Planner {
 public:
  explicit Ilqr(const PlannerOptions& o) : options_(o), mu_(o.ilqr.regularization.initial) {}

  PlanResult Plan(const DynamicsModel& model, const ControlProblem& problem,
                  const Eigen::VectorXd& x0, double t0) override {
    const uint32_t plan = plans_++;
    const int h = options_.horizon, nu = static_cast<int>(problem.u_low.size());
    const int nx = model.state_dim();
    const IlqrOptions& il = options_.ilqr;
    const IlqrOptions::Regularization& reg = il.regularization;

    Eigen::MatrixXd u = Initial(model, problem, x0, t0, plan, h, nu);
    Eigen::MatrixXd x = Rollout(model, problem, x0, t0, u, options_.integrator);
    double cost = Score(model, problem, x0, t0, u);
    gains_.assign(static_cast<size_t>(h), Eigen::MatrixXd::Zero(nu, nx));
    TrajectoryLinearization lin;
    bool stale = true;  // lin is not of the current nominal
    for (int it = 0; it < il.iterations && std::isfinite(cost); ++it) {
      if (stale) {
        lin = LinearizeTrajectory(model, problem, options_.integrator, x, u, t0);
        stale = false;
      }
      const Eigen::VectorXd vx = TerminalGradient(x.row(h).transpose());
      bool solved = Backward(lin, problem, u, vx);
      while (!solved && mu_ < reg.max) {
        mu_ = std::min(reg.max, mu_ * reg.factor);
        solved = Backward(lin, problem, u, vx);
      }
      if (!solved) break;
      gains_ = feedback_;
      LineSearch(model, problem, x0, t0, u, x);
      const Eigen::Index best = Cheapest(cost);
      if (best < 0) {
        mu_ = std::min(reg.max, mu_ * reg.factor);
        continue;
      }
      cost = costs_(best);
      for (int k = 0; k < h; ++k) u.row(k) = actions_[static_cast<size_t>(k)].row(best);
      x = Rollout(model, problem, x0, t0, u, options_.integrator);
      stale = true;
      mu_ = std::max(reg.min, mu_ / reg.factor);
    }
    // A nominal that diverged is no warm start: the next plan starts afresh.
    if (std::isfinite(cost)) {
      warm_ = u;
      warm_states_ = x;
      warm_gains_ = gains_;
    } else {
      warm_.resize(0, 0);
    }
    terminal_.reset();
    PlanResult r;
    r.plan = u;
    r.action = u.row(0).transpose();
    r.expected_cost = cost;
    r.states = std::move(x);
    r.gains = gains_;
    return r;
  }

  void Reset() override {
    warm_.resize(0, 0);
    mu_ = options_.ilqr.regularization.initial;
  }
  void Guide(const Eigen::MatrixXd& actions, TerminalCostPtr terminal) override {
    guide_ = actions;
    terminal_ = std::move(terminal);
  }

 private:
  // The previous plan shifted one step (warm_start), else as `init` says.
  Eigen::MatrixXd Initial(const DynamicsModel& model, const ControlProblem& problem,
                          const Eigen::VectorXd& x0, double t0, uint32_t plan, int h, int nu) {
    Eigen::MatrixXd u(h, nu);
    if (guide_.rows() == h && guide_.cols() == nu) {
      u = guide_.cwiseMax(problem.u_low.transpose().replicate(h, 1))
              .cwiseMin(problem.u_high.transpose().replicate(h, 1));
      guide_.resize(0, 0);
      return u;
    }
    guide_.resize(0, 0);
    if (warm_.rows() == h && warm_.cols() == nu) {
      if (options_.ilqr.warm_start == IlqrOptions::WarmStart::kPolicy) {
        return PolicyShift(model, problem, x0, t0, h);
      }
      u.topRows(h - 1) = warm_.bottomRows(h - 1);
      u.row(h - 1) = warm_.row(h - 1);
      return u;
    }
    if (options_.ilqr.init == IlqrOptions::Init::kSampling) {
      tape_.Resize(options_.population, h, nu);
      TapeDraws draws;
      draws.stream = {options_.seed, plan, 0, DrawPurpose::kUniformAction};
      RolloutBatch batch;
      batch.members = {kAggregateMember};
      RolloutOptions ro;
      ro.integrator = options_.integrator;
      Eigen::MatrixXd costs;
      DrawAndEvaluate(model, problem, x0, t0, draws, &tape_, batch, ro, &costs, &ws_);
      Eigen::Index best = 0;
      for (Eigen::Index i = 1; i < costs.rows(); ++i) {
        if (costs(i, 0) < costs(best, 0)) best = i;
      }
      return tape_.Sequence(best);
    }
    const Eigen::RowVectorXd zero = Eigen::RowVectorXd::Zero(nu)
                                        .cwiseMax(problem.u_low.transpose())
                                        .cwiseMin(problem.u_high.transpose());
    return zero.replicate(h, 1);
  }

  // The previous plan rolled from x0 as the policy it was, u_k = clip(ū_{k+1} + K_{k+1}·(x_k −
  // x̄_{k+1})), the last action repeated without feedback. On an unstable system the open-loop
  // shift is useless: the cart-double-pendulum's fast mode grows 1.68× per step, so a small
  // model error has the shifted nominal fallen by the horizon's end, and one iteration from there
  // does not recover the balance (MJPC's iLQG rolls its previous policy with its feedback).
  Eigen::MatrixXd PolicyShift(const DynamicsModel& model, const ControlProblem& problem,
                              const Eigen::VectorXd& x0, double t0, int h) {
    BatchStepper stepper(model, problem, options_.integrator);
    Eigen::MatrixXd x = x0.transpose(), u(h, warm_.cols());
    const Eigen::RowVectorXd lo = problem.u_low.transpose(), hi = problem.u_high.transpose();
    for (int k = 0; k < h; ++k) {
      const int src = std::min(k + 1, h - 1);
      Eigen::RowVectorXd a = warm_.row(src);
      if (k + 1 < h) {
        a += (x.row(0) - warm_states_.row(src)) * warm_gains_[static_cast<size_t>(src)].transpose();
        if (!a.allFinite()) a = warm_.row(src);
      }
      u.row(k) = a.cwiseMax(lo).cwiseMin(hi);
      if (k + 1 < h) stepper.Step(u.row(k), t0 + static_cast<double>(k) * problem.dt, &x);
    }
    return u;
  }

  // The planners' cost of one sequence (+∞ if it diverges).
  double Score(const DynamicsModel& model, const ControlProblem& problem, const Eigen::VectorXd& x0,
               double t0, const Eigen::MatrixXd& u) {
    actions_.resize(static_cast<size_t>(u.rows()));
    for (Eigen::Index k = 0; k < u.rows(); ++k) actions_[static_cast<size_t>(k)] = u.row(k);
    Evaluate(model, problem, x0, t0);
    return costs_(0);
  }

  // costs_ of actions_, with the guide's terminal cost where there is one.
  void Evaluate(const DynamicsModel& model, const ControlProblem& problem,
                const Eigen::VectorXd& x0, double t0) {
    EvaluateSequences(model, problem, x0, t0, actions_, &costs_, &ws_, options_.integrator,
                      terminal_ ? &terminal_states_ : nullptr);
    if (terminal_) AddTerminalCosts(*terminal_, terminal_states_, costs_, &terminal_costs_);
  }

  // The backward pass at regularization mu_ into feedforward_, feedback_; false where
  // Q_uu + μI is not positive definite or the value function turns non-finite.
  bool Backward(const TrajectoryLinearization& lin, const ControlProblem& problem,
                const Eigen::MatrixXd& u, const Eigen::VectorXd& terminal_vx) {
    const auto h = static_cast<int>(lin.a.size());
    const Eigen::Index nx = lin.a[0].rows(), nu = lin.b[0].cols();
    feedforward_.resize(static_cast<size_t>(h));
    feedback_.resize(static_cast<size_t>(h));
    Eigen::VectorXd vx = terminal_vx;
    Eigen::MatrixXd vxx = Eigen::MatrixXd::Zero(nx, nx);
    for (int k = h - 1; k >= 0; --k) {
      const auto s = static_cast<size_t>(k);
      const Eigen::MatrixXd& a = lin.a[s];
      const Eigen::MatrixXd& b = lin.b[s];
      const CostDerivatives& c = lin.cost[s];
      const Eigen::MatrixXd vxx_a = vxx * a, vxx_b = vxx * b;
      const Eigen::VectorXd qx = c.lx + a.transpose() * vx;
      const Eigen::VectorXd qu = c.lu + b.transpose() * vx;
      const Eigen::MatrixXd qxx = c.lxx + a.transpose() * vxx_a;
      const Eigen::MatrixXd quu = c.luu + b.transpose() * vxx_b;
      const Eigen::MatrixXd qux = c.lux + b.transpose() * vxx_a;
      Eigen::MatrixXd quu_reg = quu;
      quu_reg.diagonal().array() += mu_;
      if (!quu_reg.allFinite() || quu_reg.llt().info() != Eigen::Success) return false;
      const Eigen::VectorXd ub = u.row(k).transpose();
      const BoxQpResult qp = SolveBoxQp(quu_reg, qu, problem.u_low - ub, problem.u_high - ub,
                                        Eigen::VectorXd::Zero(nu));
      if (!qp.ok) return false;
      Eigen::MatrixXd gain = Eigen::MatrixXd::Zero(nu, nx);
      const std::vector<Eigen::Index> free = Indices(qp.free);
      if (!free.empty()) {
        const Eigen::LLT<Eigen::MatrixXd> llt(SubSquare(quu_reg, free));
        if (llt.info() != Eigen::Success) return false;
        const Eigen::MatrixXd gain_free = -llt.solve(Sub(qux, free));
        for (size_t i = 0; i < free.size(); ++i) {
          gain.row(free[i]) = gain_free.row(static_cast<Eigen::Index>(i));
        }
      }
      const Eigen::VectorXd& kff = qp.x;
      vx = qx + gain.transpose() * (quu * kff) + gain.transpose() * qu + qux.transpose() * kff;
      vxx = qxx + gain.transpose() * quu * gain + gain.transpose() * qux + qux.transpose() * gain;
      vxx = 0.5 * (vxx + vxx.transpose()).eval();
      if (!vx.allFinite() || !vxx.allFinite()) return false;
      feedforward_[s] = kff;
      feedback_[s] = std::move(gain);
    }
    return true;
  }

  // The closed loop u_t = clip(ū_t + α·k_t + K_t·(x_t − x̄_t)) for every step size α at once,
  // into actions_ (row i: α_i = min_step^(i/(n−1)), from 1 down), scored into costs_.
  void LineSearch(const DynamicsModel& model, const ControlProblem& problem,
                  const Eigen::VectorXd& x0, double t0, const Eigen::MatrixXd& u,
                  const Eigen::MatrixXd& x) {
    const int n = options_.ilqr.line_search_steps, h = static_cast<int>(u.rows());
    Eigen::VectorXd alpha(n);
    for (int i = 0; i < n; ++i) {
      alpha(i) = n == 1 ? 1.0 : std::pow(options_.ilqr.min_step, static_cast<double>(i) / (n - 1));
    }
    BatchStepper stepper(model, problem, options_.integrator);
    Eigen::MatrixXd xs = x0.transpose().replicate(n, 1);
    actions_.resize(static_cast<size_t>(h));
    const Eigen::RowVectorXd lo = problem.u_low.transpose(), hi = problem.u_high.transpose();
    for (int k = 0; k < h; ++k) {
      const auto s = static_cast<size_t>(k);
      Eigen::MatrixXd& step = actions_[s];
      const Eigen::MatrixXd dx = xs.rowwise() - x.row(k);
      step = (dx * feedback_[s].transpose() + alpha * feedforward_[s].transpose()).rowwise() +
             u.row(k);
      step = step.cwiseMax(lo.replicate(n, 1)).cwiseMin(hi.replicate(n, 1));
      if (k + 1 < h) stepper.Step(step, t0 + static_cast<double>(k) * problem.dt, &xs);
    }
    Evaluate(model, problem, x0, t0);
  }

  // V_x at the horizon: the terminal cost's gradient at x_H, 0 without one (or where it has
  // none or it is not finite).
  Eigen::VectorXd TerminalGradient(const Eigen::VectorXd& x_h) const {
    Eigen::VectorXd g;
    if (terminal_ && terminal_->Gradient(x_h, &g) && g.size() == x_h.size() && g.allFinite()) {
      return g;
    }
    return Eigen::VectorXd::Zero(x_h.size());
  }

  // The cheapest candidate below `cost` (the larger step on ties); -1 if none is.
  Eigen::Index Cheapest(double cost) const {
    Eigen::Index best = -1;
    for (Eigen::Index i = 0; i < costs_.size(); ++i) {
      if (costs_(i) < cost) {
        cost = costs_(i);
        best = i;
      }
    }
    return best;
  }

  PlannerOptions options_;
  double mu_;
  uint32_t plans_ = 0;
  Eigen::MatrixXd warm_, warm_states_;  // the previous plan and its nominal states
  Eigen::MatrixXd guide_;               // the next plan's first nominal (Guide), then cleared
  TerminalCostPtr terminal_;            // the next plan's terminal cost (Guide), then cleared
  Eigen::MatrixXd terminal_states_;
  Eigen::VectorXd terminal_costs_;
  std::vector<Eigen::MatrixXd> warm_gains_;
  std::vector<Eigen::VectorXd> feedforward_;
  std::vector<Eigen::MatrixXd> feedback_, gains_;
  std::vector<Eigen::MatrixXd> actions_;  // per step, one row per candidate
  Eigen::VectorXd costs_;
  ActionTape tape_;
  RolloutWorkspace ws_;
};

}  // namespace

BoxQpResult SolveBoxQp(const Eigen::MatrixXd& h, const Eigen::VectorXd& g,
                       const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                       const Eigen::VectorXd& x0) {
  const auto value = [&](const Eigen::VectorXd& v) { return 0.5 * v.dot(h * v) + g.dot(v); };
  BoxQpResult r;
  r.x = Clip(x0, lower, upper);
  double f = value(r.x);
  for (int it = 0; it < kBoxQpIterations; ++it) {
    const Eigen::VectorXd grad = g + h * r.x;
    const std::vector<bool> free_mask = FreeSet(r.x, grad, lower, upper);
    const std::vector<Eigen::Index> free = Indices(free_mask);
    if (free.empty()) break;
    // Newton on the free actions, the clamped ones held: H_ff·x_f = −(g_f + H_fc·x_c).
    Eigen::VectorXd held = r.x;
    for (Eigen::Index i : free) held(i) = 0.0;
    const Eigen::VectorXd rhs = g + h * held;
    const Eigen::LLT<Eigen::MatrixXd> llt(SubSquare(h, free));
    if (llt.info() != Eigen::Success) return r;
    const Eigen::VectorXd target = -llt.solve(Sub(rhs, free));
    Eigen::VectorXd dir = Eigen::VectorXd::Zero(r.x.size());
    for (size_t i = 0; i < free.size(); ++i) {
      dir(free[i]) = target(static_cast<Eigen::Index>(i)) - r.x(free[i]);
    }
    const double slope = grad.dot(dir);
    if (!(slope < 0)) break;  // no descent left: the free set's optimum
    double step = 1.0;
    Eigen::VectorXd next;
    double fn = f;
    for (;;) {
      next = Clip(r.x + step * dir, lower, upper);
      fn = value(next);
      if (fn - f <= kArmijo * step * slope) break;
      step *= kBacktrack;
      if (step < kBoxQpMinStep) break;
    }
    if (!(fn < f)) break;
    const double gained = f - fn;
    r.x = next;
    f = fn;
    if (gained <= 1e-14 * (1.0 + std::abs(f))) break;
  }
  r.free = FreeSet(r.x, g + h * r.x, lower, upper);
  const std::vector<Eigen::Index> free = Indices(r.free);
  r.ok = free.empty() || SubSquare(h, free).llt().info() == Eigen::Success;
  return r;
}

std::unique_ptr<Planner> MakeIlqrPlanner(const PlannerOptions& options) {
  if (options.kind != PlannerOptions::Kind::kIlqr) {
    throw Error(ErrorCode::kInternal, "MakeIlqrPlanner: the options are not iLQR's");
  }
  return std::make_unique<Ilqr>(options);
}

}  // namespace sindyrl
