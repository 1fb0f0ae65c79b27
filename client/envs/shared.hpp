#pragma once
// What the environments' own files share (client/envs/*.cpp); not for the rest of the client.

#include <Eigen/Dense>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "envs.hpp"

namespace sindyrl::envs {

constexpr int kSubsteps = 4;  // RK4 substeps per control step

// The swing-up metrics over the states reached after each action, x_1..x_T: success (every one
// of the last 100 is up), the step from which the run stays up to its end (null when the last
// state is not up), and the largest angle error over the last 100.
nlohmann::json UprightMetrics(const Trajectory& tr, const std::function<double(int)>& error,
                              const std::function<bool(int)>& up);

// −Σ_{k<T} ℓ(x_k, u_k, t_k): the state before each action scored, as Gymnasium's reward.
double Return(const Environment& env, const Trajectory& tr);

// The cost terms the environments' problems are made of: w·wrap(θ − target)² of the angle whose
// cos is at `cos_index` (its sin at cos_index + 1), w·x_i², and w·u².
CostTerm AngleTerm(int cos_index, double target, double weight);
CostTerm StateTerm(int index, double weight);
CostTerm ActionTerm(double weight);

// The planner settings the environments' defaults are built from.
PlannerOptions RandomShooting(int population, int horizon);
// CEM with the core's smoothing and initial spread; warm-started by construction.
PlannerOptions CemPlanner(int population, int horizon, int iterations);
// iLQR from zeros, the contract's line search and regularization (settings measured with the
// oracle on seeds 100–104, docs/design.md "iLQR").
PlannerOptions IlqrPlanner(int horizon, int iterations);

// ---- the (cos θ, sin θ, θ̇) environments: pendulum and gym-pendulum ----

// The study's pendulum settings (docs/experiments.md); gym-pendulum starts from them.
EnvDefaults AngleEnvDefaults(double noise);
// (cos θ, sin θ, θ̇) of (θ, θ̇).
Eigen::VectorXd AngleObservation(const Eigen::VectorXd& x);
// Bounds ±u_max, the pair (0, 1), cost (θ − target)² + 0.1·θ̇² + 0.001·u².
ControlProblem AngleControlProblem(double dt, double u_max, double target);
// The pendulum and Gymnasium's θ̈ per element, from the Accel the simulator steps with
// (Accel(sin θ, θ̇, u) on Eigen arrays), and the kinematics of the pair.
//
// The Jacobian's constants: θ̈ = a·sin θ − b·θ̇ + c·u.
template <typename Accel>
class AngleModel : public DynamicsModel {
 public:
  AngleModel(Accel accel, double a, double b, double c) : accel_(accel), a_(a), b_(b), c_(c) {}
  std::string kind() const override { return "true"; }
  int state_dim() const override { return 3; }
  int action_dim() const override { return 1; }
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::MatrixXd* xdot, ModelScratch* scratch) const override {
    (void)t, (void)scratch;
    xdot->resize(x.rows(), 3);
    xdot->col(0) = -x.col(1).cwiseProduct(x.col(2));
    xdot->col(1) = x.col(0).cwiseProduct(x.col(2));
    const Eigen::ArrayXd s = x.col(1).array(), w = x.col(2).array(), f = u.col(0).array();
    xdot->col(2) = accel_(s, w, f).matrix();
  }
  // Exact, for the iLQR planner.
  void Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t, Eigen::MatrixXd* a,
                Eigen::MatrixXd* b) const override {
    (void)u, (void)t;
    a->setZero(3, 3);
    (*a)(0, 1) = -x(2);
    (*a)(0, 2) = -x(1);
    (*a)(1, 0) = x(2);
    (*a)(1, 2) = x(0);
    (*a)(2, 1) = a_;
    (*a)(2, 2) = -b_;
    b->setZero(3, 1);
    (*b)(2, 0) = c_;
  }

 private:
  Accel accel_;
  double a_, b_, c_;
};

}  // namespace sindyrl::envs
