// Gymnasium's Pendulum-v1: the semi-implicit Euler step of θ̈ = 3g/(2l)·sin θ + 3/(ml²)·u with
// the speed clipped to ±8, |u| ≤ 2, and its reward as the stage cost.

#include <algorithm>
#include <cmath>

#include "names.hpp"
#include "shared.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

constexpr double kG = 10.0, kM = 1.0, kL = 1.0, kMaxSpeed = 8.0, kMaxTorque = 2.0;

// θ̈ at (sin θ, θ̇) under u (θ̇ is no part of it; the speed clip is the step's), for the
// simulator (doubles) and the oracle's model (Eigen arrays).
struct GymAccel {
  auto operator()(const auto& sin_th, const auto& thdot, const auto& u) const {
    (void)thdot;
    return 3.0 * kG / (2.0 * kL) * sin_th + 3.0 / (kM * kL * kL) * u;
  }
};

class GymPendulum : public Environment {
 public:
  std::string name() const override { return names::kGymPendulum; }
  double dt() const override { return 0.05; }
  int episode_steps() const override { return 200; }
  double u_low() const override { return -kMaxTorque; }
  double u_high() const override { return kMaxTorque; }
  std::vector<std::string> state_names() const override { return {"theta", "theta_dot"}; }
  std::vector<std::string> observation_names() const override {
    return {"cos_th", "sin_th", "thdot"};
  }
  // CEM by default (docs/experiments.md: chosen on seeds 100–109).
  EnvDefaults defaults() const override {
    EnvDefaults d = envs::AngleEnvDefaults(0.0);
    d.planner = PlannerOptions::Kind::kCem;
    d.ilqr = envs::IlqrPlanner(20, 5);
    // Plan from the 15th transition (the degree-2 library's 15 features, the fewest a fit
    // takes) and refit every 5: the exploration steps are most of what episode 1 loses.
    d.min_samples = 15;
    d.refit_every = 5;
    // A quarter of the study's NN training per transition: 2,000 steps of learning curves
    // at 80 gradient steps per transition would cost more than the whole paper's budget.
    d.nn_refit_every = 10;
    d.nn_steps = 200;
    // dyna: a training after every 50 transitions, 40,000 surrogate steps each (ten PPO
    // iterations of 4,000), 10 epochs instead of sindy-rl's 30 — the paper's budget — and
    // midpoint targets, whose kinematic rows carry fewer spurious terms for the policy to
    // exploit (docs/experiments.md: chosen on seeds 100–104).
    d.dyna_refit_every = 50;
    d.dyna_policy = {{"steps_per_fit", 40000}, {"ppo", {{"epochs", 10}}}};
    d.dyna_model = {{"derivative", "midpoint"}};
    return d;
  }

  Eigen::VectorXd InitialState(Rng* rng) const override {
    Eigen::VectorXd x(2);
    x(0) = rng->Uniform(-M_PI, M_PI);
    x(1) = rng->Uniform(-1.0, 1.0);
    return x;
  }
  // Gymnasium's semi-implicit Euler step (no RK4): speed first, clipped, then the angle.
  Eigen::VectorXd Step(const Eigen::VectorXd& x, double u, double) const override {
    const double th = x(0), thdot = x(1), h = dt();
    double next_thdot = thdot + GymAccel{}(std::sin(th), thdot, u) * h;
    next_thdot = std::clamp(next_thdot, -kMaxSpeed, kMaxSpeed);
    Eigen::VectorXd next(2);
    next << th + next_thdot * h, next_thdot;
    return next;
  }
  Eigen::VectorXd Observe(const Eigen::VectorXd& x) const override {
    return envs::AngleObservation(x);
  }
  double StageCost(const Eigen::VectorXd& x, double u, double) const override {
    const double a = GymNormalize(x(0));
    return a * a + 0.1 * x(1) * x(1) + 0.001 * u * u;
  }
  std::vector<std::string> extra_columns() const override { return {"reward"}; }
  std::vector<std::optional<double>> Extras(const Eigen::VectorXd& x, std::optional<double> u,
                                            double t) const override {
    if (!u) return {std::nullopt};
    return {-StageCost(x, *u, t)};
  }

  ControlProblem Problem() const override {
    return envs::AngleControlProblem(dt(), kMaxTorque, 0.0);
  }
  ModelPtr TrueModel() const override {
    return std::make_shared<envs::AngleModel<GymAccel>>(GymAccel{}, 3.0 * kG / (2.0 * kL), 0.0,
                                                        3.0 / (kM * kL * kL));
  }

  json Metrics(const Trajectory& tr) const override {
    return {{"return", envs::Return(*this, tr)}};
  }
  EnvReport report() const override {
    EnvReport r;
    r.headline = EnvReport::Headline::kReturn;
    r.label = "Pendulum-v1";
    return r;
  }
};

}  // namespace

// The registry's entry (registry.cpp).
namespace envs {
std::unique_ptr<Environment> MakeGymPendulum() { return std::make_unique<GymPendulum>(); }
}  // namespace envs

double GymNormalize(double a) {
  const double m = 2.0 * M_PI;
  double r = std::fmod(a + M_PI, m);
  if (r != 0.0 && r < 0.0) r += m;  // Python's % takes the divisor's sign
  return r - M_PI;
}

}  // namespace sindyrl
