#pragma once
// The benchmark environments, exactly as the project's benchmark definition fixes them
// (restated in docs/environments.md): the true simulator, the observation, the cost, the metrics,
// and the pieces a session or the client-side oracle needs (names, bounds, angle pairs, true RHS).
//
// Seeds: one Rng per episode draws the initial state first (in state order), then, when σ > 0,
// the observation noise of x_0, x_1, ... (one normal per observed component, in order).

#include <Eigen/Dense>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/random.hpp"
#include "cost/cost.hpp"
#include "model/dynamics_model.hpp"
#include "planner/planner.hpp"

namespace sindyrl {

// Per-environment settings of the experiments (docs/experiments.md gives the reasons).
struct EnvDefaults {
  double noise = 0.0;  // observation σ of `run` when --noise is not given
  // The planner every planning agent (and the oracle) uses unless told otherwise, and the
  // settings of each kind on this environment (the seed is the run's).
  PlannerOptions::Kind planner = PlannerOptions::Kind::kRandomShooting;
  PlannerOptions random_shooting;
  PlannerOptions cem;
  std::optional<PlannerOptions> ilqr;  // only where measured; else CEM's horizon, iLQR's defaults
  // The sindy/ls library: polynomial terms up to this degree (none: only the explicit terms),
  // then the explicit terms (the daemon's term grammar, e.g. "sin_th*thdot^2").
  std::optional<int> library_degree = 2;
  std::vector<std::string> library_terms;
  // model.library.angle_identities; none: the daemon's default (reduce when angles are declared).
  std::optional<std::string> angle_identities;
  double threshold = 0.05;        // STLSQ threshold
  double stlsq_alpha = 1e-4;      // STLSQ ridge α
  int64_t refit_every = 25;       // online SINDy-RL
  int64_t refit_window = 400;     // online SINDy-RL sliding window
  int64_t min_samples = 100;      // exploration before the first fit
  int offline_transitions = 100;  // sindy-offline dataset size
  int64_t nn_refit_every = 5;     // the nn agent's refit cadence
  int nn_steps = 400;             // the nn agent's gradient steps per refit
  // model.mechanics of a mass-matrix model ({"coordinates", "velocities"} over the observation
  // names); null for systems that are not mechanical. A session body whose model.form is
  // mass_matrix gets it unless it states its own (CompleteSessionBody).
  nlohmann::json mechanics;
  // The dyna agents: agent.policy over the contract's defaults (the run's seed and train
  // "sync" are the client's), and the refit cadence that sets how often the policy trains.
  nlohmann::json dyna_policy = nlohmann::json::object();
  nlohmann::json dyna_model = nlohmann::json::object();  // merged over the SINDy model's fields
  int64_t dyna_refit_every = 100;
};

// One episode's true trajectory: x[k] at t[k] = k·dt (k = 0..T), u[k] applied over step k.
struct Trajectory {
  std::vector<double> t;
  std::vector<Eigen::VectorXd> x;
  std::vector<double> u;
  int steps() const { return static_cast<int>(u.size()); }
};

class Environment {
 public:
  virtual ~Environment() = default;

  virtual std::string name() const = 0;
  virtual double dt() const = 0;
  virtual int episode_steps() const = 0;
  virtual double u_low() const = 0;
  virtual double u_high() const = 0;
  // CSV names of the true state ("theta", "theta_dot") and the observation (session state names).
  virtual std::vector<std::string> state_names() const = 0;
  int state_dim() const { return static_cast<int>(state_names().size()); }
  virtual std::vector<std::string> observation_names() const = 0;
  virtual EnvDefaults defaults() const = 0;

  virtual Eigen::VectorXd InitialState(Rng* rng) const = 0;
  // One control step of dt from x at time t under the (already clipped) action u.
  virtual Eigen::VectorXd Step(const Eigen::VectorXd& x, double u, double t) const = 0;
  // The noise-free observation of a true state.
  virtual Eigen::VectorXd Observe(const Eigen::VectorXd& x) const = 0;
  // The spec's stage cost of the true state x at time t under u.
  virtual double StageCost(const Eigen::VectorXd& x, double u, double t) const = 0;

  // Extra columns of `simulate` (oscillator: p_ref, omega2, gamma; gym-pendulum: reward), the
  // values of a row at time t; u is empty on the final row.
  virtual std::vector<std::string> extra_columns() const { return {}; }
  virtual std::vector<std::optional<double>> Extras(const Eigen::VectorXd& x,
                                                    std::optional<double> u, double t) const {
    (void)x, (void)u, (void)t;
    return {};
  }

  // The problem half of a session body: names, dt, bounds, angles, cost.
  virtual nlohmann::json SessionProblem() const = 0;
  // The same problem for the core's planner (observation coordinates), and the true RHS there.
  virtual ControlProblem Problem() const = 0;
  virtual ModelPtr TrueModel() const = 0;
  // The spec's metrics of a finished episode (tracking_mse, success, return, ...).
  virtual nlohmann::json Metrics(const Trajectory& trajectory) const = 0;

  double Clip(double u) const;
  // Observe(x) + σ·N(0, 1) per component, drawn from rng in component order (none when σ = 0).
  Eigen::VectorXd ObserveNoisy(const Eigen::VectorXd& x, double sigma, Rng* rng) const;
};

struct PendulumParams {
  double g = 9.81;
  double b = 0.1;
};

// Only the tests change it: b = 0 makes the energy a constant of the motion.
struct CartDoublePendulumParams {
  double b = 0.1;  // cart friction, N·s/m
};

// Builds "pendulum", "oscillator", "gym-pendulum", "cartpole" or "cart-double-pendulum". Throws
// std::invalid_argument naming the known environments otherwise.
std::unique_ptr<Environment> MakeEnvironment(const std::string& name);
std::unique_ptr<Environment> MakePendulum(const PendulumParams& params);
std::unique_ptr<Environment> MakeCartDoublePendulum(const CartDoublePendulumParams& params);
const std::vector<std::string>& EnvironmentNames();

// The oscillator's parameter schedule (three phases, smoothstep s(x) = 3x² − 2x³).
double Smoothstep(double x);
double OscillatorOmega2(double t);
double OscillatorGamma(double t);
double OscillatorReference(double t);  // p_ref(t) = sin(2π·t/10)

// Classic RK4 over one control step of dt in `substeps` equal substeps; f(t, y) is evaluated at
// each stage's own time. V is a fixed-size Eigen vector.
template <typename F, typename V>
V Rk4(const F& f, const V& y0, double t0, double dt, int substeps) {
  const double h = dt / substeps;
  V y = y0;
  for (int j = 0; j < substeps; ++j) {
    const double t = t0 + j * h;
    const V k1 = f(t, y);
    const V k2 = f(t + 0.5 * h, (y + 0.5 * h * k1).eval());
    const V k3 = f(t + 0.5 * h, (y + 0.5 * h * k2).eval());
    const V k4 = f(t + h, (y + h * k3).eval());
    y += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return y;
}

// PILCO's cart-pole: (ẍ, θ̈) at (ẋ, cos θ, sin θ, θ̇) under the force u.
struct CartpoleAccel {
  double xddot = 0.0, thddot = 0.0;
};
CartpoleAccel CartpoleAcceleration(double xdot, double cos_th, double sin_th, double thdot,
                                   double u);

// PILCO's cart-double-pendulum: (ẍ, θ̈₁, θ̈₂) solving M(q)·q̈ = r at (ẋ, cos θ₁, sin θ₁, cos θ₂,
// sin θ₂, θ̇₁, θ̇₂) under the force u with cart friction b. The simulator (at cos, sin of its
// angles) and the oracle's model (at the observed pairs) both call it.
struct CartDoublePendulumAccel {
  double xddot = 0.0, th1ddot = 0.0, th2ddot = 0.0;
};
CartDoublePendulumAccel CartDoublePendulumAcceleration(double xdot, double c1, double s1, double c2,
                                                       double s2, double th1dot, double th2dot,
                                                       double u, double b);
// PILCO's saturating cost of a true state: 1 − exp(−d²/(2·0.5²)), d the outer tip's distance
// from the upright tip (0, 1.2).
double CartDoublePendulumPilcoCost(const Eigen::VectorXd& x);

// Gymnasium's angle_normalize: ((a + π) mod 2π) − π with Python's floor modulo.
double GymNormalize(double a);

}  // namespace sindyrl
