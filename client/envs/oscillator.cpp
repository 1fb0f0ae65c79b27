// The study's oscillator: p̈ = −ω²(t)·p − γ(t)·ṗ + u with a three-phase schedule, tracking
// p_ref(t) = sin(2π·t/10); RK4 at dt 0.05, |u| ≤ 4.

#include <algorithm>
#include <cmath>

#include "names.hpp"
#include "shared.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

// v̇ at (p, v) under u at time t, for the simulator (doubles, each RK4 stage's time) and the
// oracle's model (Eigen columns, the rollout step's time).
auto OscillatorAccel(double t, const auto& p, const auto& v, const auto& u) {
  return -OscillatorOmega2(t) * p - OscillatorGamma(t) * v + u;
}

class OscillatorModel : public DynamicsModel {
 public:
  std::string kind() const override { return "true"; }
  int state_dim() const override { return 2; }
  int action_dim() const override { return 1; }
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::MatrixXd* xdot, ModelScratch* scratch) const override {
    (void)scratch;
    xdot->resize(x.rows(), 2);
    xdot->col(0) = x.col(1);
    xdot->col(1) = OscillatorAccel(t, x.col(0), x.col(1), u.col(0));
  }
  void Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t, Eigen::MatrixXd* a,
                Eigen::MatrixXd* b) const override {
    (void)x, (void)u;
    a->resize(2, 2);
    *a << 0.0, 1.0, -OscillatorOmega2(t), -OscillatorGamma(t);
    b->resize(2, 1);
    *b << 0.0, 1.0;
  }
};

class Oscillator : public Environment {
 public:
  std::string name() const override { return names::kOscillator; }
  double dt() const override { return 0.05; }
  int episode_steps() const override { return 1000; }
  double u_low() const override { return -4.0; }
  double u_high() const override { return 4.0; }
  std::vector<std::string> state_names() const override { return {"p", "v"}; }
  std::vector<std::string> observation_names() const override { return {"p", "v"}; }
  EnvDefaults defaults() const override {
    EnvDefaults d;
    d.noise = 0.0;
    d.planner = PlannerOptions::Kind::kRandomShooting;
    d.random_shooting = envs::RandomShooting(500, 20);
    d.cem = envs::CemPlanner(200, 20, 5);  // the benchmark definition's reference figure
    d.library_degree = 2;
    d.threshold = 0.05;
    d.refit_every = 10;
    d.refit_window = 100;
    d.min_samples = 10;
    d.offline_transitions = 100;
    // dyna: a training per 50 transitions, so the policy follows the drift (the paper's budget).
    d.dyna_refit_every = 50;
    d.dyna_policy = {{"steps_per_fit", 20000}, {"ppo", {{"epochs", 10}}}};
    return d;
  }

  Eigen::VectorXd InitialState(Rng* rng) const override {
    Eigen::VectorXd x(2);
    x(0) = rng->Uniform(-0.1, 0.1);
    x(1) = 0.0;
    return x;
  }
  Eigen::VectorXd Step(const Eigen::VectorXd& x, double u, double t) const override {
    auto f = [&](double s, const Eigen::Vector2d& y) {
      return Eigen::Vector2d(y(1), OscillatorAccel(s, y(0), y(1), u));
    };
    return Rk4(f, Eigen::Vector2d(x(0), x(1)), t, dt(), envs::kSubsteps);
  }
  Eigen::VectorXd Observe(const Eigen::VectorXd& x) const override { return x; }
  double StageCost(const Eigen::VectorXd& x, double u, double t) const override {
    const double e = x(0) - OscillatorReference(t);
    return e * e + 0.01 * u * u;
  }
  std::vector<std::string> extra_columns() const override { return {"p_ref", "omega2", "gamma"}; }
  std::vector<std::optional<double>> Extras(const Eigen::VectorXd&, std::optional<double>,
                                            double t) const override {
    return {OscillatorReference(t), OscillatorOmega2(t), OscillatorGamma(t)};
  }

  ControlProblem Problem() const override {
    ControlProblem p;
    p.dt = dt();
    p.u_low = Eigen::VectorXd::Constant(1, u_low());
    p.u_high = Eigen::VectorXd::Constant(1, u_high());
    CostTerm track;
    track.kind = CostTerm::Kind::kStateReference;
    track.index = 0;
    track.reference.amplitude = 1.0;
    track.reference.period = 10.0;
    track.weight = 1.0;
    p.cost = Cost({track, envs::ActionTerm(0.01)});
    return p;
  }
  ModelPtr TrueModel() const override { return std::make_shared<OscillatorModel>(); }

  json Metrics(const Trajectory& tr) const override {
    const int n = tr.steps();
    double sum = 0.0;
    for (int k = 1; k <= n; ++k) {
      const double e = tr.x[k](0) - OscillatorReference(tr.t[k]);
      sum += e * e;
    }
    return {{"tracking_mse", n > 0 ? json(sum / n) : json(nullptr)}};
  }
  EnvReport report() const override {
    EnvReport r;
    r.headline = EnvReport::Headline::kTrackingMse;
    r.study = true;
    r.physics = EnvReport::Physics::kStiffnessDamping;
    r.true_terms = {{"p", "v"}, {"v", "p"}, {"v", "v"}, {"v", "u"}};
    r.label = names::kOscillator;
    return r;
  }
};

}  // namespace

// The registry's entry (registry.cpp).
namespace envs {
std::unique_ptr<Environment> MakeOscillator() { return std::make_unique<Oscillator>(); }
}  // namespace envs

double Smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

double OscillatorOmega2(double t) {
  if (t < 15.0) return 1.0 + 3.0 * Smoothstep(t / 15.0);
  if (t < 30.0) return 4.0 - 2.0 * Smoothstep((t - 15.0) / 15.0);
  return 2.0;
}

double OscillatorGamma(double t) {
  if (t < 15.0) return 0.5 - 0.4 * Smoothstep(t / 15.0);
  if (t < 30.0) return 0.1 + 0.2 * Smoothstep((t - 15.0) / 15.0);
  return 0.3;
}

double OscillatorReference(double t) { return std::sin(2.0 * M_PI * t / 10.0); }

}  // namespace sindyrl
