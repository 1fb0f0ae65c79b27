// The pendulum swing-up (the study's): θ̈ = −b·θ̇ − g·sin θ + u, RK4 at dt 0.05, |u| ≤ 4.

#include <cmath>

#include "names.hpp"
#include "shared.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

// θ̈ at (sin θ, θ̇) under u, for the simulator (doubles) and the oracle's model (Eigen arrays).
struct PendulumAccel {
  double g, b;
  auto operator()(const auto& sin_th, const auto& thdot, const auto& u) const {
    return -b * thdot - g * sin_th + u;
  }
};

class Pendulum : public Environment {
 public:
  explicit Pendulum(const PendulumParams& params) : params_(params) {}
  std::string name() const override { return names::kPendulum; }
  double dt() const override { return 0.05; }
  int episode_steps() const override { return 400; }
  double u_low() const override { return -4.0; }
  double u_high() const override { return 4.0; }
  std::vector<std::string> state_names() const override { return {"theta", "theta_dot"}; }
  std::vector<std::string> observation_names() const override {
    return {"cos_th", "sin_th", "thdot"};
  }
  EnvDefaults defaults() const override {
    EnvDefaults d = envs::AngleEnvDefaults(0.01);
    // The study's rows reproduce the study's method: the full library, 1, cos² and sin² together.
    d.angle_identities = "keep";
    d.ilqr = envs::IlqrPlanner(40, 3);
    return d;
  }

  Eigen::VectorXd InitialState(Rng* rng) const override {
    Eigen::VectorXd x(2);
    x(0) = rng->Uniform(-0.2, 0.2);
    x(1) = rng->Uniform(-0.2, 0.2);
    return x;
  }
  Eigen::VectorXd Step(const Eigen::VectorXd& x, double u, double t) const override {
    const PendulumAccel accel = Accel();
    auto f = [&](double, const Eigen::Vector2d& y) {
      return Eigen::Vector2d(y(1), accel(std::sin(y(0)), y(1), u));
    };
    return Rk4(f, Eigen::Vector2d(x(0), x(1)), t, dt(), envs::kSubsteps);
  }
  Eigen::VectorXd Observe(const Eigen::VectorXd& x) const override {
    return envs::AngleObservation(x);
  }
  double StageCost(const Eigen::VectorXd& x, double u, double) const override {
    const double e = WrapAngle(x(0) - M_PI);
    return e * e + 0.1 * x(1) * x(1) + 0.001 * u * u;
  }

  ControlProblem Problem() const override {
    return envs::AngleControlProblem(dt(), u_high(), M_PI);
  }
  ModelPtr TrueModel() const override {
    return std::make_shared<envs::AngleModel<PendulumAccel>>(Accel(), -params_.g, params_.b, 1.0);
  }

  json Metrics(const Trajectory& tr) const override {
    auto error = [&](int k) { return std::abs(WrapAngle(tr.x[k](0) - M_PI)); };
    return envs::UprightMetrics(tr, error, [&](int k) { return error(k) < 0.3; });
  }
  EnvReport report() const override {
    EnvReport r;
    r.headline = EnvReport::Headline::kSwingUp;
    r.study = true;
    r.physics = EnvReport::Physics::kGravityFriction;
    r.true_terms = {{"cos_th", "sin_th thdot"},
                    {"sin_th", "cos_th thdot"},
                    {"thdot", "sin_th"},
                    {"thdot", "thdot"},
                    {"thdot", "u"}};
    r.label = names::kPendulum;
    return r;
  }

 private:
  PendulumAccel Accel() const { return {params_.g, params_.b}; }
  PendulumParams params_;
};

}  // namespace

std::unique_ptr<Environment> MakePendulum(const PendulumParams& params) {
  return std::make_unique<Pendulum>(params);
}

// The registry's entry (registry.cpp).
namespace envs {
std::unique_ptr<Environment> MakeDefaultPendulum() { return MakePendulum(PendulumParams{}); }
}  // namespace envs

}  // namespace sindyrl
