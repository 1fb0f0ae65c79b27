#include "control/linearize.hpp"

#include <cmath>

#include "core/error.hpp"

namespace sindyrl {
namespace {

// f at one point through Derivative, as the rollouts' generic path evaluates it.
class PointModel {
 public:
  PointModel(const DynamicsModel& model, const Eigen::VectorXd& u)
      : model_(model), u_(u.transpose()) {}

  Eigen::VectorXd Value(const Eigen::VectorXd& x, double t) {
    x_ = x.transpose();
    model_.Derivative(x_, u_, t, &out_, &scratch_);
    return out_.row(0).transpose();
  }

  // ∂f/∂(x, u) at (x(s), u) of a stage point x(s) whose own derivatives are dx_dx, dx_du: the
  // stage's derivatives of f with respect to the step's x and u.
  void Chain(const Eigen::VectorXd& x, double t, const Eigen::MatrixXd& dx_dx,
             const Eigen::MatrixXd& dx_du, Eigen::MatrixXd* df_dx, Eigen::MatrixXd* df_du) {
    model_.Jacobian(x, u_.row(0).transpose(), t, &a_, &b_);
    *df_dx = a_ * dx_dx;
    *df_du = a_ * dx_du + b_;
  }

 private:
  const DynamicsModel& model_;
  Eigen::MatrixXd u_, x_, out_, a_, b_;
  ModelScratch scratch_;
};

}  // namespace

void ProjectAnglesJacobian(const std::vector<AnglePair>& angles, const Eigen::VectorXd& pre,
                           Eigen::MatrixXd* jac) {
  for (const AnglePair& pair : angles) {
    const double c = pre(pair.cos_index), s = pre(pair.sin_index);
    const double r = std::hypot(c, s);
    if (!(r > 0)) continue;  // ProjectAngles leaves a pair at the origin unchanged
    const double pc = c / r, ps = s / r;
    // (I − p·pᵀ)/r
    const double m00 = (1.0 - pc * pc) / r, m01 = -pc * ps / r, m11 = (1.0 - ps * ps) / r;
    const Eigen::RowVectorXd rc = jac->row(pair.cos_index), rs = jac->row(pair.sin_index);
    jac->row(pair.cos_index) = m00 * rc + m01 * rs;
    jac->row(pair.sin_index) = m01 * rc + m11 * rs;
  }
}

StepLinearization LinearizeStep(const DynamicsModel& model, const ControlProblem& problem,
                                Integrator integrator, const Eigen::VectorXd& x,
                                const Eigen::VectorXd& u, double t) {
  const int nx = model.state_dim(), nu = model.action_dim();
  if (x.size() != nx || u.size() != nu) {
    throw Error(ErrorCode::kInternal, "LinearizeStep: x or u does not fit the model");
  }
  for (const AnglePair& p : problem.angles) {
    if (p.cos_index < 0 || p.cos_index >= nx || p.sin_index < 0 || p.sin_index >= nx) {
      throw Error(ErrorCode::kInternal, "LinearizeStep: an angle pair outside the state");
    }
  }
  PointModel f(model, u);
  const double dt = problem.dt;
  const Eigen::MatrixXd eye = Eigen::MatrixXd::Identity(nx, nx);
  const Eigen::MatrixXd no_u = Eigen::MatrixXd::Zero(nx, nu);
  StepLinearization out;
  Eigen::VectorXd pre;  // the state before the projection
  if (model.time() == ModelTime::kDiscrete) {
    pre = f.Value(x, t);
    f.Chain(x, t, eye, no_u, &out.a, &out.b);
  } else if (integrator == Integrator::kEuler) {
    const Eigen::VectorXd k1 = f.Value(x, t);
    pre = x + dt * k1;
    Eigen::MatrixXd d1x, d1u;
    f.Chain(x, t, eye, no_u, &d1x, &d1u);
    out.a = eye + dt * d1x;
    out.b = dt * d1u;
  } else {
    // The stages and their order are the rollouts' (planner/rollout.cpp, GenericRows::Step).
    const double h = 0.5 * dt;
    Eigen::MatrixXd d1x, d1u, d2x, d2u, d3x, d3u, d4x, d4u;
    const Eigen::VectorXd k1 = f.Value(x, t);
    f.Chain(x, t, eye, no_u, &d1x, &d1u);
    const Eigen::VectorXd x2 = x + h * k1;
    const Eigen::VectorXd k2 = f.Value(x2, t + h);
    f.Chain(x2, t + h, eye + h * d1x, h * d1u, &d2x, &d2u);
    const Eigen::VectorXd x3 = x + h * k2;
    const Eigen::VectorXd k3 = f.Value(x3, t + h);
    f.Chain(x3, t + h, eye + h * d2x, h * d2u, &d3x, &d3u);
    const Eigen::VectorXd x4 = x + dt * k3;
    const Eigen::VectorXd k4 = f.Value(x4, t + dt);
    f.Chain(x4, t + dt, eye + dt * d3x, dt * d3u, &d4x, &d4u);
    pre = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    out.a = eye + (dt / 6.0) * (d1x + 2.0 * d2x + 2.0 * d3x + d4x);
    out.b = (dt / 6.0) * (d1u + 2.0 * d2u + 2.0 * d3u + d4u);
  }
  Eigen::MatrixXd projected = pre.transpose();
  ProjectAngles(problem.angles, &projected);
  out.x_next = projected.row(0).transpose();
  ProjectAnglesJacobian(problem.angles, pre, &out.a);
  ProjectAnglesJacobian(problem.angles, pre, &out.b);
  return out;
}

TrajectoryLinearization LinearizeTrajectory(const DynamicsModel& model,
                                            const ControlProblem& problem, Integrator integrator,
                                            const Eigen::MatrixXd& states,
                                            const Eigen::MatrixXd& actions, double t0) {
  const Eigen::Index h = actions.rows();
  if (states.rows() < h || states.cols() != model.state_dim() ||
      actions.cols() != model.action_dim()) {
    throw Error(ErrorCode::kInternal, "LinearizeTrajectory: states or actions do not fit");
  }
  TrajectoryLinearization out;
  out.a.reserve(static_cast<size_t>(h));
  out.b.reserve(static_cast<size_t>(h));
  out.cost.resize(static_cast<size_t>(h));
  for (Eigen::Index k = 0; k < h; ++k) {
    const Eigen::VectorXd x = states.row(k).transpose(), u = actions.row(k).transpose();
    const double t = t0 + static_cast<double>(k) * problem.dt;
    StepLinearization step = LinearizeStep(model, problem, integrator, x, u, t);
    out.a.push_back(std::move(step.a));
    out.b.push_back(std::move(step.b));
    problem.cost.Derivatives(x, u, t, &out.cost[static_cast<size_t>(k)]);
  }
  return out;
}

}  // namespace sindyrl
