#pragma once
// The linear view of the planner's step, for linearize, LQR and an iLQR planner: one step
// x_{k+1} = F(x_k, u_k) exactly as rollouts take it (the map of a discrete model; one Euler or
// classical RK4 step of a continuous one, u held over the step, the stages at t, t + dt/2,
// t + dt/2, t + dt), then every declared angle pair put back on the unit circle; and its exact
// derivatives, by the chain rule through the integrator's stages and the projection, from the
// model's own exact Jacobian (DynamicsModel::Jacobian). Nothing here is differenced.
//
// The projection matters: (c, s) ↦ (c, s)/‖(c, s)‖ has derivative (I − p·pᵀ)/‖(c, s)‖ with p
// the projected point, which maps the radial direction to 0. Without it a step's (A_d, B_d)
// keep the redundant radial direction of every pair at eigenvalue ≈ 1 (a model that conserves
// c² + s² neither grows nor shrinks it), an uncontrollable mode that a Riccati equation cannot
// settle; with it that eigenvalue is 0.

#include <Eigen/Dense>
#include <vector>

#include "core/angle_pair.hpp"
#include "cost/cost.hpp"
#include "model/dynamics_model.hpp"
#include "planner/planner.hpp"

namespace sindyrl {

struct StepLinearization {
  Eigen::VectorXd x_next;  // F(x, u): the state the rollout would reach
  Eigen::MatrixXd a;       // A_d = ∂F/∂x, nx × nx
  Eigen::MatrixXd b;       // B_d = ∂F/∂u, nx × nu
};

// One step of `model` from (x, u) at time t, as rollouts with `problem`'s dt and angle pairs and
// `integrator` take it. Error(kInternal) when the model has no exact derivatives or the
// shapes do not fit.
StepLinearization LinearizeStep(const DynamicsModel& model, const ControlProblem& problem,
                                Integrator integrator, const Eigen::VectorXd& x,
                                const Eigen::VectorXd& u, double t);

// The projection's chain rule: `pre` is a state before ProjectAngles; multiplies the rows of
// each pair in *jac (any number of columns: a derivative of `pre`) by the projection's
// derivative at `pre`. A pair at the origin is left as ProjectAngles leaves it (identity).
void ProjectAnglesJacobian(const std::vector<AnglePair>& angles, const Eigen::VectorXd& pre,
                           Eigen::MatrixXd* jac);

// Everything an iLQR backward pass needs along a nominal trajectory: per step k < H the step's
// A_d, B_d at (x_k, u_k, t0 + k·dt) and the stage cost's gradient and Gauss–Newton Hessian there.
struct TrajectoryLinearization {
  std::vector<Eigen::MatrixXd> a, b;  // H each
  std::vector<CostDerivatives> cost;  // H
};

// states: at least H rows of nx (x_0 … x_{H−1}; Rollout's H + 1 rows do), actions: H × nu.
TrajectoryLinearization LinearizeTrajectory(const DynamicsModel& model,
                                            const ControlProblem& problem, Integrator integrator,
                                            const Eigen::MatrixXd& states,
                                            const Eigen::MatrixXd& actions, double t0);

}  // namespace sindyrl
