#pragma once
// The environment interface every benchmark environment implements (client/envs/*.cpp, one
// file each), the registry MakeEnvironment reads, and the pieces they share. What the benchmark
// definition fixes (docs/environments.md) is in each environment's own file.
//
// Seeds: one Rng per episode draws the initial state first (in state order), then, when σ > 0,
// the observation noise of x_0, x_1, ... (one normal per observed component, in order).

#include <Eigen/Dense>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/random.hpp"
#include "cost/cost.hpp"
#include "model/dynamics_model.hpp"
#include "planner/planner.hpp"

namespace sindyrl {

// What the paper's report (client/paper_*.cpp) reads of an environment instead of its name.
struct EnvReport {
  // The headline of its runs: results.json's aggregate and the study's table that lists them
  // (tracking: Table 1; swing-up: the success table; return: "Beyond the study").
  enum class Headline { kNone, kTrackingMse, kSwingUp, kReturn };
  Headline headline = Headline::kNone;
  // One of the study's environments: its SINDy models' final equations are reported with the
  // study's (the others' in "Beyond the study").
  bool study = false;
  // results.json's stays_upright_from_env_step and stays_upright_within_1000_steps.
  bool stays_upright = false;
  // The physics the recovered-parameters section reads off a sparse model (none: not read):
  // g and b of the pendulum's θ̈ row, or the oscillator's ω²(t) and γ(t).
  enum class Physics { kNone, kGravityFriction, kStiffnessDamping };
  Physics physics = Physics::kNone;
  // (state, feature) of the terms the true continuous dynamics have, over the observation names
  // and the daemon's feature names; the spurious-term counts are against them.
  std::vector<std::pair<std::string, std::string>> true_terms;
  // The environment's name in figure titles and captions ("Pendulum-v1").
  std::string label;
};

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
  virtual std::vector<std::string> action_names() const { return {"u"}; }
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

  // The problem for the core's planner (observation coordinates): dt, bounds, angles, cost.
  virtual ControlProblem Problem() const = 0;
  // The problem half of a session body, Problem() over the observation and action names
  // (WriteSessionProblem): name, state_names, action_names, dt, bounds, angles, cost.
  nlohmann::json SessionProblem() const;
  // The true RHS in observation coordinates, for the oracle: from the code Step integrates.
  virtual ModelPtr TrueModel() const = 0;
  // The spec's metrics of a finished episode (tracking_mse, success, return, ...).
  virtual nlohmann::json Metrics(const Trajectory& trajectory) const = 0;
  // What the paper's report reads of this environment's runs.
  virtual EnvReport report() const { return {}; }
  // The mechanics fits' state distribution (client/paper/mechanics_fit.cpp): a uniform box over the
  // true state, (low, high) per component, drawn in state order; empty where no fit is made.
  virtual std::vector<std::pair<double, double>> fit_box() const { return {}; }

  double Clip(double u) const;
  // Observe(x) + σ·N(0, 1) per component, drawn from rng in component order (none when σ = 0).
  Eigen::VectorXd ObserveNoisy(const Eigen::VectorXd& x, double sigma, Rng* rng) const;
};

// Builds the environment of that name (EnvironmentNames). Throws std::invalid_argument naming
// the known environments otherwise.
std::unique_ptr<Environment> MakeEnvironment(const std::string& name);
// The environments' names in the registry's order (client/envs/registry.cpp).
const std::vector<std::string>& EnvironmentNames();
// What the report reads of the named environment (MakeEnvironment(name)->report()).
EnvReport ReportOf(const std::string& name);

// The session body's problem part: the problem over the observation and action names.
nlohmann::json WriteSessionProblem(const std::string& name,
                                   const std::vector<std::string>& state_names,
                                   const std::vector<std::string>& action_names,
                                   const ControlProblem& problem);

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

}  // namespace sindyrl
