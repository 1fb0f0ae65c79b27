#include "envs.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

namespace sindyrl {

using nlohmann::json;

namespace {

constexpr int kSubsteps = 4;  // RK4 substeps per control step

// The swing-up metrics over the states reached after each action, x_1..x_T: success (every one
// of the last 100 is up), the step from which the run stays up to its end (null when the last
// state is not up), and the largest angle error over the last 100.
json UprightMetrics(const Trajectory& tr, const std::function<double(int)>& error,
                    const std::function<bool(int)>& up) {
  const int n = tr.steps();
  const int tail = std::min(100, n);
  bool success = n > 0;
  double tail_max = 0.0;
  for (int k = n - tail + 1; k <= n; ++k) {
    success = success && up(k);
    tail_max = std::max(tail_max, error(k));
  }
  json from = nullptr;
  if (n > 0 && up(n)) {
    int k = n;
    while (k > 1 && up(k - 1)) --k;
    from = k;
  }
  return {{"success", success}, {"upright_from_step", from}, {"last100_max_error", tail_max}};
}

// ---- the true right-hand sides in observation coordinates, for the oracle ----

// (cos θ, sin θ, θ̇) with θ̈ = a·sin θ + c·u − b·θ̇: the pendulum (a = −g) and Gymnasium's
// (a = 3g/2l, c = 3/ml², b = 0, its speed clip being no part of the RHS).
class AngleModel : public DynamicsModel {
 public:
  AngleModel(double a, double b, double c) : a_(a), b_(b), c_(c) {}
  std::string kind() const override { return "true"; }
  int state_dim() const override { return 3; }
  int action_dim() const override { return 1; }
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::MatrixXd* xdot, ModelScratch* scratch) const override {
    (void)t, (void)scratch;
    xdot->resize(x.rows(), 3);
    xdot->col(0) = -x.col(1).cwiseProduct(x.col(2));
    xdot->col(1) = x.col(0).cwiseProduct(x.col(2));
    xdot->col(2) = a_ * x.col(1) - b_ * x.col(2) + c_ * u.col(0);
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
  double a_, b_, c_;
};

// (p, v) with the time-varying ω²(t), γ(t) read at the rollout step's time.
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
    xdot->col(1) = -OscillatorOmega2(t) * x.col(0) - OscillatorGamma(t) * x.col(1) + u.col(0);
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

json Bounds(double lo, double hi) { return {{"low", {lo}}, {"high", {hi}}}; }

// The session body's problem part for the two (cos θ, sin θ, θ̇) environments.
json AngleProblem(const std::string& name, double dt, double u_max, double target) {
  return {
      {"name", name},
      {"state_names", {"cos_th", "sin_th", "thdot"}},
      {"action_names", {"u"}},
      {"dt", dt},
      {"action_bounds", Bounds(-u_max, u_max)},
      {"angles", {{{"cos", "cos_th"}, {"sin", "sin_th"}}}},
      {"cost",
       {{"terms",
         {{{"angle", {{"cos", "cos_th"}, {"sin", "sin_th"}}}, {"target", target}, {"weight", 1.0}},
          {{"state", "thdot"}, {"target", 0.0}, {"weight", 0.1}},
          {{"action", "u"}, {"weight", 0.001}}}}}},
  };
}

ControlProblem AngleControlProblem(double dt, double u_max, double target) {
  ControlProblem p;
  p.dt = dt;
  p.u_low = Eigen::VectorXd::Constant(1, -u_max);
  p.u_high = Eigen::VectorXd::Constant(1, u_max);
  p.angles = {AnglePair{0, 1}};
  CostTerm angle;
  angle.kind = CostTerm::Kind::kAngle;
  angle.index = 0;
  angle.sin_index = 1;
  angle.target = target;
  angle.weight = 1.0;
  CostTerm speed;
  speed.kind = CostTerm::Kind::kState;
  speed.index = 2;
  speed.weight = 0.1;
  CostTerm effort;
  effort.kind = CostTerm::Kind::kAction;
  effort.index = 0;
  effort.weight = 0.001;
  p.cost = Cost({angle, speed, effort});
  return p;
}

Eigen::VectorXd AngleObservation(const Eigen::VectorXd& x) {
  Eigen::VectorXd o(3);
  o << std::cos(x(0)), std::sin(x(0)), x(1);
  return o;
}

PlannerOptions RandomShooting(int population, int horizon) {
  PlannerOptions p;
  p.kind = PlannerOptions::Kind::kRandomShooting;
  p.population = population;
  p.horizon = horizon;
  return p;
}

// CEM with the core's smoothing and initial spread; warm-started by construction.
// iLQR from zeros, the contract's line search and regularization (settings measured with the
// oracle on seeds 100–104, docs/design.md "iLQR").
PlannerOptions IlqrPlanner(int horizon, int iterations) {
  PlannerOptions p;
  p.kind = PlannerOptions::Kind::kIlqr;
  p.horizon = horizon;
  p.ilqr.iterations = iterations;
  return p;
}

PlannerOptions CemPlanner(int population, int horizon, int iterations) {
  PlannerOptions p;
  p.kind = PlannerOptions::Kind::kCem;
  p.population = population;
  p.horizon = horizon;
  p.cem.iterations = iterations;
  return p;
}

// The study's pendulum settings (docs/experiments.md); gym-pendulum starts from them.
EnvDefaults AngleEnvDefaults(double noise) {
  EnvDefaults d;
  d.noise = noise;
  d.planner = PlannerOptions::Kind::kRandomShooting;
  d.random_shooting = RandomShooting(500, 30);
  d.cem = CemPlanner(200, 30, 5);  // the benchmark definition's reference figure
  d.library_degree = 2;
  d.threshold = 0.05;
  d.refit_every = 10;
  d.refit_window = 400;
  d.min_samples = 50;
  d.offline_transitions = 100;
  return d;
}

// ---- pendulum ----

class Pendulum : public Environment {
 public:
  explicit Pendulum(const PendulumParams& params) : params_(params) {}
  std::string name() const override { return "pendulum"; }
  double dt() const override { return 0.05; }
  int episode_steps() const override { return 400; }
  double u_low() const override { return -4.0; }
  double u_high() const override { return 4.0; }
  std::vector<std::string> state_names() const override { return {"theta", "theta_dot"}; }
  std::vector<std::string> observation_names() const override {
    return {"cos_th", "sin_th", "thdot"};
  }
  EnvDefaults defaults() const override {
    EnvDefaults d = AngleEnvDefaults(0.01);
    // The study's rows reproduce the study's method: the full library, 1, cos² and sin² together.
    d.angle_identities = "keep";
    d.ilqr = IlqrPlanner(40, 3);
    return d;
  }

  Eigen::VectorXd InitialState(Rng* rng) const override {
    Eigen::VectorXd x(2);
    x(0) = rng->Uniform(-0.2, 0.2);
    x(1) = rng->Uniform(-0.2, 0.2);
    return x;
  }
  Eigen::VectorXd Step(const Eigen::VectorXd& x, double u, double t) const override {
    const double g = params_.g, b = params_.b;
    auto f = [&](double, const Eigen::Vector2d& y) {
      return Eigen::Vector2d(y(1), -b * y(1) - g * std::sin(y(0)) + u);
    };
    return Rk4(f, Eigen::Vector2d(x(0), x(1)), t, dt(), kSubsteps);
  }
  Eigen::VectorXd Observe(const Eigen::VectorXd& x) const override { return AngleObservation(x); }
  double StageCost(const Eigen::VectorXd& x, double u, double) const override {
    const double e = WrapAngle(x(0) - M_PI);
    return e * e + 0.1 * x(1) * x(1) + 0.001 * u * u;
  }

  json SessionProblem() const override { return AngleProblem("pendulum", dt(), 4.0, M_PI); }
  ControlProblem Problem() const override { return AngleControlProblem(dt(), 4.0, M_PI); }
  ModelPtr TrueModel() const override {
    return std::make_shared<AngleModel>(-params_.g, params_.b, 1.0);
  }

  json Metrics(const Trajectory& tr) const override {
    auto error = [&](int k) { return std::abs(WrapAngle(tr.x[k](0) - M_PI)); };
    return UprightMetrics(tr, error, [&](int k) { return error(k) < 0.3; });
  }

 private:
  PendulumParams params_;
};

// ---- oscillator ----

class Oscillator : public Environment {
 public:
  std::string name() const override { return "oscillator"; }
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
    d.random_shooting = RandomShooting(500, 20);
    d.cem = CemPlanner(200, 20, 5);  // the benchmark definition's reference figure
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
      return Eigen::Vector2d(y(1), -OscillatorOmega2(s) * y(0) - OscillatorGamma(s) * y(1) + u);
    };
    return Rk4(f, Eigen::Vector2d(x(0), x(1)), t, dt(), kSubsteps);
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

  json SessionProblem() const override {
    return {
        {"name", "oscillator"},
        {"state_names", {"p", "v"}},
        {"action_names", {"u"}},
        {"dt", dt()},
        {"action_bounds", Bounds(-4.0, 4.0)},
        {"cost",
         {{"terms",
           {{{"state", "p"},
             {"reference",
              {{"sine", {{"amplitude", 1.0}, {"period", 10.0}, {"phase", 0.0}, {"offset", 0.0}}}}},
             {"weight", 1.0}},
            {{"action", "u"}, {"weight", 0.01}}}}}},
    };
  }
  ControlProblem Problem() const override {
    ControlProblem p;
    p.dt = dt();
    p.u_low = Eigen::VectorXd::Constant(1, -4.0);
    p.u_high = Eigen::VectorXd::Constant(1, 4.0);
    CostTerm track;
    track.kind = CostTerm::Kind::kStateReference;
    track.index = 0;
    track.reference.amplitude = 1.0;
    track.reference.period = 10.0;
    track.weight = 1.0;
    CostTerm effort;
    effort.kind = CostTerm::Kind::kAction;
    effort.index = 0;
    effort.weight = 0.01;
    p.cost = Cost({track, effort});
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
};

// ---- gym-pendulum (Gymnasium Pendulum-v1) ----

class GymPendulum : public Environment {
 public:
  static constexpr double kG = 10.0, kM = 1.0, kL = 1.0, kMaxSpeed = 8.0, kMaxTorque = 2.0;

  std::string name() const override { return "gym-pendulum"; }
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
    EnvDefaults d = AngleEnvDefaults(0.0);
    d.planner = PlannerOptions::Kind::kCem;
    d.ilqr = IlqrPlanner(20, 5);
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
    double next_thdot =
        thdot + (3.0 * kG / (2.0 * kL) * std::sin(th) + 3.0 / (kM * kL * kL) * u) * h;
    next_thdot = std::clamp(next_thdot, -kMaxSpeed, kMaxSpeed);
    Eigen::VectorXd next(2);
    next << th + next_thdot * h, next_thdot;
    return next;
  }
  Eigen::VectorXd Observe(const Eigen::VectorXd& x) const override { return AngleObservation(x); }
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

  json SessionProblem() const override {
    return AngleProblem("gym-pendulum", dt(), kMaxTorque, 0.0);
  }
  ControlProblem Problem() const override { return AngleControlProblem(dt(), kMaxTorque, 0.0); }
  ModelPtr TrueModel() const override {
    return std::make_shared<AngleModel>(3.0 * kG / (2.0 * kL), 0.0, 3.0 / (kM * kL * kL));
  }

  json Metrics(const Trajectory& tr) const override {
    double ret = 0.0;
    for (int k = 0; k < tr.steps(); ++k) ret -= StageCost(tr.x[k], tr.u[k], tr.t[k]);
    return {{"return", ret}};
  }
};

// ---- cartpole (PILCO's cart-pole swing-up) ----

constexpr double kCartMass = 0.5, kPoleMass = 0.5, kPoleLength = 0.5, kCartG = 9.82,
                 kCartFriction = 0.1, kCartForce = 10.0;

// The true RHS in observation coordinates (x, ẋ, cos θ, sin θ, θ̇), for the oracle.
class CartpoleModel : public DynamicsModel {
 public:
  std::string kind() const override { return "true"; }
  int state_dim() const override { return 5; }
  int action_dim() const override { return 1; }
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::MatrixXd* xdot, ModelScratch* scratch) const override {
    (void)t, (void)scratch;
    xdot->resize(x.rows(), 5);
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      const CartpoleAccel a = CartpoleAcceleration(x(i, 1), x(i, 2), x(i, 3), x(i, 4), u(i, 0));
      (*xdot)(i, 0) = x(i, 1);
      (*xdot)(i, 1) = a.xddot;
      (*xdot)(i, 2) = -x(i, 3) * x(i, 4);
      (*xdot)(i, 3) = x(i, 2) * x(i, 4);
      (*xdot)(i, 4) = a.thddot;
    }
  }
  // Exact: the quotient rule on CartpoleAcceleration's two fractions.
  void Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t, Eigen::MatrixXd* a,
                Eigen::MatrixXd* b) const override {
    (void)t;
    const double M = kCartMass, m = kPoleMass, l = kPoleLength, g = kCartG, f = kCartFriction;
    const double v = x(1), c = x(2), s = x(3), w = x(4), force = u(0);
    const double d1 = 4.0 * (M + m) - 3.0 * m * c * c, dd1_dc = -6.0 * m * c;
    const double n1 = 2.0 * m * l * w * w * s + 3.0 * m * g * s * c + 4.0 * force - 4.0 * f * v;
    const double d2 = l * d1, dd2_dc = l * dd1_dc;
    const double n2 =
        -3.0 * m * l * w * w * s * c - 6.0 * (M + m) * g * s - 6.0 * (force - f * v) * c;
    // ∂(n/d) from ∂n (and ∂d, nonzero in c only).
    const auto q1 = [&](double dn, double dd) { return (dn * d1 - n1 * dd) / (d1 * d1); };
    const auto q2 = [&](double dn, double dd) { return (dn * d2 - n2 * dd) / (d2 * d2); };
    a->setZero(5, 5);
    (*a)(0, 1) = 1.0;
    (*a)(1, 1) = q1(-4.0 * f, 0.0);
    (*a)(1, 2) = q1(3.0 * m * g * s, dd1_dc);
    (*a)(1, 3) = q1(2.0 * m * l * w * w + 3.0 * m * g * c, 0.0);
    (*a)(1, 4) = q1(4.0 * m * l * w * s, 0.0);
    (*a)(2, 3) = -w;
    (*a)(2, 4) = -s;
    (*a)(3, 2) = w;
    (*a)(3, 4) = c;
    (*a)(4, 1) = q2(6.0 * f * c, 0.0);
    (*a)(4, 2) = q2(-3.0 * m * l * w * w * s - 6.0 * (force - f * v), dd2_dc);
    (*a)(4, 3) = q2(-3.0 * m * l * w * w * c - 6.0 * (M + m) * g, 0.0);
    (*a)(4, 4) = q2(-6.0 * m * l * w * s * c, 0.0);
    b->setZero(5, 1);
    (*b)(1, 0) = q1(4.0, 0.0);
    (*b)(4, 0) = q2(-6.0 * c, 0.0);
  }
};

class Cartpole : public Environment {
 public:
  std::string name() const override { return "cartpole"; }
  double dt() const override { return 0.05; }
  int episode_steps() const override { return 400; }
  double u_low() const override { return -kCartForce; }
  double u_high() const override { return kCartForce; }
  std::vector<std::string> state_names() const override {
    return {"x", "x_dot", "theta", "theta_dot"};
  }
  std::vector<std::string> observation_names() const override {
    return {"x", "xdot", "cos_th", "sin_th", "thdot"};
  }
  EnvDefaults defaults() const override;

  Eigen::VectorXd InitialState(Rng* rng) const override {
    Eigen::VectorXd x(4);
    for (int i = 0; i < 4; ++i) x(i) = rng->Uniform(-0.1, 0.1);
    return x;
  }
  Eigen::VectorXd Step(const Eigen::VectorXd& x, double u, double t) const override {
    using V4 = Eigen::Matrix<double, 4, 1>;
    auto f = [&](double, const V4& y) {
      const CartpoleAccel a = CartpoleAcceleration(y(1), std::cos(y(2)), std::sin(y(2)), y(3), u);
      return V4(y(1), a.xddot, y(3), a.thddot);
    };
    return Rk4(f, V4(x(0), x(1), x(2), x(3)), t, dt(), kSubsteps);
  }
  Eigen::VectorXd Observe(const Eigen::VectorXd& x) const override {
    Eigen::VectorXd o(5);
    o << x(0), x(1), std::cos(x(2)), std::sin(x(2)), x(3);
    return o;
  }
  double StageCost(const Eigen::VectorXd& x, double u, double) const override {
    const double e = WrapAngle(x(2) - M_PI);
    return e * e + 0.1 * x(0) * x(0) + 0.01 * x(3) * x(3) + 0.001 * u * u;
  }

  json SessionProblem() const override {
    return {
        {"name", "cartpole"},
        {"state_names", {"x", "xdot", "cos_th", "sin_th", "thdot"}},
        {"action_names", {"u"}},
        {"dt", dt()},
        {"action_bounds", Bounds(-kCartForce, kCartForce)},
        {"angles", {{{"cos", "cos_th"}, {"sin", "sin_th"}}}},
        {"cost",
         {{"terms",
           {{{"angle", {{"cos", "cos_th"}, {"sin", "sin_th"}}}, {"target", M_PI}, {"weight", 1.0}},
            {{"state", "x"}, {"target", 0.0}, {"weight", 0.1}},
            {{"state", "thdot"}, {"target", 0.0}, {"weight", 0.01}},
            {{"action", "u"}, {"weight", 0.001}}}}}},
    };
  }
  ControlProblem Problem() const override {
    ControlProblem p;
    p.dt = dt();
    p.u_low = Eigen::VectorXd::Constant(1, -kCartForce);
    p.u_high = Eigen::VectorXd::Constant(1, kCartForce);
    p.angles = {AnglePair{2, 3}};
    CostTerm angle;
    angle.kind = CostTerm::Kind::kAngle;
    angle.index = 2;
    angle.sin_index = 3;
    angle.target = M_PI;
    angle.weight = 1.0;
    CostTerm position;
    position.kind = CostTerm::Kind::kState;
    position.index = 0;
    position.weight = 0.1;
    CostTerm speed;
    speed.kind = CostTerm::Kind::kState;
    speed.index = 4;
    speed.weight = 0.01;
    CostTerm effort;
    effort.kind = CostTerm::Kind::kAction;
    effort.index = 0;
    effort.weight = 0.001;
    p.cost = Cost({angle, position, speed, effort});
    return p;
  }
  ModelPtr TrueModel() const override { return std::make_shared<CartpoleModel>(); }

  // Over the states reached after each action, x_1..x_T, as for the pendulum; the return
  // sums −ℓ over the steps (the state before each action), as gym-pendulum's does.
  json Metrics(const Trajectory& tr) const override {
    const int n = tr.steps();
    auto error = [&](int k) { return std::abs(WrapAngle(tr.x[k](2) - M_PI)); };
    auto up = [&](int k) { return error(k) < 0.3 && std::abs(tr.x[k](0)) < 2.4; };
    json out = UprightMetrics(tr, error, up);
    double ret = 0.0;
    for (int k = 0; k < n; ++k) ret -= StageCost(tr.x[k], tr.u[k], tr.t[k]);
    out["return"] = ret;
    return out;
  }
};

EnvDefaults Cartpole::defaults() const {
  EnvDefaults d;
  d.noise = 0.0;
  d.planner = PlannerOptions::Kind::kCem;
  d.random_shooting = RandomShooting(500, 30);
  // 10 iterations from a narrow start (10% of the force range), no smoothing: the wide default
  // start returns noisy first actions that shake the pole out of the success band.
  d.cem = CemPlanner(300, 30, 10);
  d.cem.cem.init_std = 0.1;
  d.cem.cem.alpha = 0.0;
  // The previous plan as a policy (chosen on seeds 100–104: with SINDy 5/5 upright from step
  // 63–159 at 20 × 3, 5/5 from 116–184 with the open-loop shift, 4/5 at 15 × 3 and 30 × 3).
  d.ilqr = IlqrPlanner(20, 3);
  d.ilqr->ilqr.warm_start = IlqrOptions::WarmStart::kPolicy;
  // The terms of the true accelerations' numerators (the rational 1/(4 − 1.5·cos²θ) left to
  // the coefficients) and the kinematics; no polynomial terms (docs/experiments.md).
  d.library_degree = std::nullopt;
  d.library_terms = {
      "xdot", "sin_th*thdot", "cos_th*thdot", "sin_th",         "sin_th*cos_th",
      "u",    "u*cos_th",     "xdot*cos_th",  "sin_th*thdot^2", "cos_th*sin_th*thdot^2"};
  d.threshold = 0.05;
  d.refit_every = 10;
  d.refit_window = 400;
  d.min_samples = 50;
  d.offline_transitions = 100;
  // json::array: a two-element list whose first entry is a string would read as an object.
  d.mechanics = {
      {"coordinates", nlohmann::json::array({"x", {{"cos", "cos_th"}, {"sin", "sin_th"}}})},
      {"velocities", nlohmann::json::array({"xdot", "thdot"})}};
  // dyna: as on Pendulum-v1, a training per 100 transitions (the paper's budget), in the
  // mass-matrix model: in the explicit library's the policy finds rollouts the model lets
  // grow without bound and the cart runs off (0 of 5); in the mechanics' own form it swings
  // up and holds (seeds 100–102: from real step 838, 1223, 822; docs/experiments.md).
  d.dyna_refit_every = 100;
  d.dyna_policy = {{"steps_per_fit", 40000}, {"ppo", {{"epochs", 10}}}};
  d.dyna_model = {{"form", "mass_matrix"}, {"derivative", "midpoint"}};
  return d;
}

// ---- cart-double-pendulum (PILCO's six-state swing-up) ----

constexpr double kCdpForce = 20.0;
// PILCO's constants: a 0.5 kg cart, two uniform 0.5 kg rods of 0.6 m, g = 9.82; and the mass
// matrix's entries they give (the benchmark definition's M_t, a₁, a₂, J₁, J₂, k).
constexpr double kCdpCart = 0.5, kCdpMass = 0.5, kCdpLink = 0.6, kCdpG = 9.82;
constexpr double kCdpTotalMass = kCdpCart + 2.0 * kCdpMass;  // 1.5
constexpr double kCdpA1 = 1.5 * kCdpMass * kCdpLink;         // 0.45: link 1, link 2 at its tip
constexpr double kCdpA2 = 0.5 * kCdpMass * kCdpLink;         // 0.15
constexpr double kCdpJ1 = (4.0 / 3.0) * kCdpMass * kCdpLink * kCdpLink;  // 0.24 about the cart
constexpr double kCdpJ2 = kCdpMass * kCdpLink * kCdpLink / 3.0;          // 0.06 about the joint
constexpr double kCdpK = 0.5 * kCdpMass * kCdpLink * kCdpLink;           // 0.09: the coupling

// M(q) at the pairs' cos and sin, cos(θ₁ − θ₂) = c₁c₂ + s₁s₂.
Eigen::Matrix3d CdpMassMatrix(double c1, double s1, double c2, double s2) {
  const double c12 = c1 * c2 + s1 * s2;
  Eigen::Matrix3d m;
  m << kCdpTotalMass, kCdpA1 * c1, kCdpA2 * c2,  //
      kCdpA1 * c1, kCdpJ1, kCdpK * c12,          //
      kCdpA2 * c2, kCdpK * c12, kCdpJ2;
  return m;
}

// The true RHS in observation coordinates (x, ẋ, cos θ₁, sin θ₁, cos θ₂, sin θ₂, θ̇₁, θ̇₂), for
// the oracle: the simulator's accelerations read at the pairs.
class CartDoublePendulumModel : public DynamicsModel {
 public:
  explicit CartDoublePendulumModel(double b) : b_(b) {}
  std::string kind() const override { return "true"; }
  int state_dim() const override { return 8; }
  int action_dim() const override { return 1; }
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::MatrixXd* xdot, ModelScratch* scratch) const override {
    (void)t, (void)scratch;
    xdot->resize(x.rows(), 8);
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      const CartDoublePendulumAccel a = CartDoublePendulumAcceleration(
          x(i, 1), x(i, 2), x(i, 3), x(i, 4), x(i, 5), x(i, 6), x(i, 7), u(i, 0), b_);
      (*xdot)(i, 0) = x(i, 1);
      (*xdot)(i, 1) = a.xddot;
      (*xdot)(i, 2) = -x(i, 3) * x(i, 6);
      (*xdot)(i, 3) = x(i, 2) * x(i, 6);
      (*xdot)(i, 4) = -x(i, 5) * x(i, 7);
      (*xdot)(i, 5) = x(i, 4) * x(i, 7);
      (*xdot)(i, 6) = a.th1ddot;
      (*xdot)(i, 7) = a.th2ddot;
    }
  }
  // Exact: M·q̈ = r differentiated, ∂q̈/∂z = M⁻¹·(∂r/∂z − ∂M/∂z·q̈), for z each of ẋ, the pairs'
  // cos and sin, the two angular velocities and u (the kinematic rows are bilinear).
  void Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t, Eigen::MatrixXd* a,
                Eigen::MatrixXd* b) const override {
    (void)t;
    const double v = x(1), c1 = x(2), s1 = x(3), c2 = x(4), s2 = x(5), w1 = x(6), w2 = x(7);
    const double s12 = s1 * c2 - c1 * s2;
    const CartDoublePendulumAccel acc =
        CartDoublePendulumAcceleration(v, c1, s1, c2, s2, w1, w2, u(0), b_);
    const Eigen::Vector3d q(acc.xddot, acc.th1ddot, acc.th2ddot);
    const Eigen::LLT<Eigen::Matrix3d> m(CdpMassMatrix(c1, s1, c2, s2));
    // ∂M/∂z has a₁ or a₂ in the cart's row and column and k·∂c₁₂/∂z in the links' pair.
    const auto dq = [&](const Eigen::Vector3d& dr, double d01, double d02, double d12) {
      Eigen::Matrix3d dm = Eigen::Matrix3d::Zero();
      dm(0, 1) = dm(1, 0) = d01;
      dm(0, 2) = dm(2, 0) = d02;
      dm(1, 2) = dm(2, 1) = kCdpK * d12;
      return Eigen::Vector3d(m.solve(dr - dm * q));
    };
    const double k = kCdpK, g1 = kCdpA1 * kCdpG, g2 = kCdpA2 * kCdpG;
    // Columns of q̈'s Jacobian; ∂s₁₂ is −s₂, c₂, s₁, −c₁ for c₁, s₁, c₂, s₂.
    const Eigen::Vector3d d_v = dq({-b_, 0.0, 0.0}, 0, 0, 0);
    const Eigen::Vector3d d_c1 = dq({0.0, k * w2 * w2 * s2, -k * w1 * w1 * s2}, kCdpA1, 0, c2);
    const Eigen::Vector3d d_s1 =
        dq({kCdpA1 * w1 * w1, -g1 - k * w2 * w2 * c2, k * w1 * w1 * c2}, 0, 0, s2);
    const Eigen::Vector3d d_c2 = dq({0.0, -k * w2 * w2 * s1, k * w1 * w1 * s1}, 0, kCdpA2, c1);
    const Eigen::Vector3d d_s2 =
        dq({kCdpA2 * w2 * w2, k * w2 * w2 * c1, -g2 - k * w1 * w1 * c1}, 0, 0, s1);
    const Eigen::Vector3d d_w1 = dq({2 * kCdpA1 * w1 * s1, 0.0, 2 * k * w1 * s12}, 0, 0, 0);
    const Eigen::Vector3d d_w2 = dq({2 * kCdpA2 * w2 * s2, -2 * k * w2 * s12, 0.0}, 0, 0, 0);
    const Eigen::Vector3d d_u = dq({1.0, 0.0, 0.0}, 0, 0, 0);
    a->setZero(8, 8);
    (*a)(0, 1) = 1.0;
    (*a)(2, 3) = -w1, (*a)(2, 6) = -s1;
    (*a)(3, 2) = w1, (*a)(3, 6) = c1;
    (*a)(4, 5) = -w2, (*a)(4, 7) = -s2;
    (*a)(5, 4) = w2, (*a)(5, 7) = c2;
    const int rows[3] = {1, 6, 7};  // ẍ, θ̈₁, θ̈₂
    for (int r = 0; r < 3; ++r) {
      (*a)(rows[r], 1) = d_v(r);
      (*a)(rows[r], 2) = d_c1(r);
      (*a)(rows[r], 3) = d_s1(r);
      (*a)(rows[r], 4) = d_c2(r);
      (*a)(rows[r], 5) = d_s2(r);
      (*a)(rows[r], 6) = d_w1(r);
      (*a)(rows[r], 7) = d_w2(r);
    }
    b->setZero(8, 1);
    for (int r = 0; r < 3; ++r) (*b)(rows[r], 0) = d_u(r);
  }

 private:
  double b_;
};

class CartDoublePendulum : public Environment {
 public:
  explicit CartDoublePendulum(const CartDoublePendulumParams& params) : params_(params) {}
  std::string name() const override { return "cart-double-pendulum"; }
  double dt() const override { return 0.05; }
  int episode_steps() const override { return 400; }
  double u_low() const override { return -kCdpForce; }
  double u_high() const override { return kCdpForce; }
  std::vector<std::string> state_names() const override {
    return {"x", "x_dot", "theta1", "theta2", "theta1_dot", "theta2_dot"};
  }
  std::vector<std::string> observation_names() const override {
    return {"x", "xdot", "cos_th1", "sin_th1", "cos_th2", "sin_th2", "th1dot", "th2dot"};
  }
  EnvDefaults defaults() const override;

  // Independent Gaussians in state order: x, ẋ ~ N(0, 0.1²), θ₁, θ₂ ~ N(0, 0.01²), θ̇₁, θ̇₂ ~
  // N(0, 0.1²).
  Eigen::VectorXd InitialState(Rng* rng) const override {
    static constexpr double kStd[6] = {0.1, 0.1, 0.01, 0.01, 0.1, 0.1};
    Eigen::VectorXd x(6);
    for (int i = 0; i < 6; ++i) x(i) = rng->Normal(0.0, kStd[i]);
    return x;
  }
  Eigen::VectorXd Step(const Eigen::VectorXd& x, double u, double t) const override {
    using V6 = Eigen::Matrix<double, 6, 1>;
    auto f = [&](double, const V6& y) {
      const CartDoublePendulumAccel a =
          CartDoublePendulumAcceleration(y(1), std::cos(y(2)), std::sin(y(2)), std::cos(y(3)),
                                         std::sin(y(3)), y(4), y(5), u, params_.b);
      V6 d;
      d << y(1), a.xddot, y(4), y(5), a.th1ddot, a.th2ddot;
      return d;
    };
    V6 y0;
    y0 << x(0), x(1), x(2), x(3), x(4), x(5);
    return Rk4(f, y0, t, dt(), kSubsteps);
  }
  Eigen::VectorXd Observe(const Eigen::VectorXd& x) const override {
    Eigen::VectorXd o(8);
    o << x(0), x(1), std::cos(x(2)), std::sin(x(2)), std::cos(x(3)), std::sin(x(3)), x(4), x(5);
    return o;
  }
  double StageCost(const Eigen::VectorXd& x, double u, double) const override {
    const double e1 = WrapAngle(x(2) - M_PI), e2 = WrapAngle(x(3) - M_PI);
    return e1 * e1 + e2 * e2 + 1.0 * x(0) * x(0) + 0.3 * x(1) * x(1) +
           0.05 * (x(4) * x(4) + x(5) * x(5)) + 1e-4 * u * u;
  }

  json SessionProblem() const override {
    const json pair1 = {{"cos", "cos_th1"}, {"sin", "sin_th1"}};
    const json pair2 = {{"cos", "cos_th2"}, {"sin", "sin_th2"}};
    return {
        {"name", "cart-double-pendulum"},
        {"state_names", observation_names()},
        {"action_names", {"u"}},
        {"dt", dt()},
        {"action_bounds", Bounds(-kCdpForce, kCdpForce)},
        {"angles", {pair1, pair2}},
        {"cost",
         {{"terms",
           {{{"angle", pair1}, {"target", M_PI}, {"weight", 1.0}},
            {{"angle", pair2}, {"target", M_PI}, {"weight", 1.0}},
            {{"state", "x"}, {"target", 0.0}, {"weight", 1.0}},
            {{"state", "xdot"}, {"target", 0.0}, {"weight", 0.3}},
            {{"state", "th1dot"}, {"target", 0.0}, {"weight", 0.05}},
            {{"state", "th2dot"}, {"target", 0.0}, {"weight", 0.05}},
            {{"action", "u"}, {"weight", 1e-4}}}}}},
    };
  }
  ControlProblem Problem() const override {
    ControlProblem p;
    p.dt = dt();
    p.u_low = Eigen::VectorXd::Constant(1, -kCdpForce);
    p.u_high = Eigen::VectorXd::Constant(1, kCdpForce);
    p.angles = {AnglePair{2, 3}, AnglePair{4, 5}};
    std::vector<CostTerm> terms;
    for (int c : {2, 4}) {
      CostTerm angle;
      angle.kind = CostTerm::Kind::kAngle;
      angle.index = c;
      angle.sin_index = c + 1;
      angle.target = M_PI;
      angle.weight = 1.0;
      terms.push_back(angle);
    }
    const std::pair<int, double> kStateWeights[] = {{0, 1.0}, {1, 0.3}, {6, 0.05}, {7, 0.05}};
    for (const auto& [index, weight] : kStateWeights) {
      CostTerm state;
      state.kind = CostTerm::Kind::kState;
      state.index = index;
      state.weight = weight;
      terms.push_back(state);
    }
    CostTerm effort;
    effort.kind = CostTerm::Kind::kAction;
    effort.index = 0;
    effort.weight = 1e-4;
    terms.push_back(effort);
    p.cost = Cost(terms);
    return p;
  }
  ModelPtr TrueModel() const override {
    return std::make_shared<CartDoublePendulumModel>(params_.b);
  }

  // As the cart-pole's, both angles in the band; pilco_cost is the mean of PILCO's saturating
  // cost over the states reached after each action (PILCO's rollout scores the next state).
  json Metrics(const Trajectory& tr) const override {
    const int n = tr.steps();
    auto error = [&](int k) {
      return std::max(std::abs(WrapAngle(tr.x[k](2) - M_PI)),
                      std::abs(WrapAngle(tr.x[k](3) - M_PI)));
    };
    auto up = [&](int k) { return error(k) < 0.3 && std::abs(tr.x[k](0)) < 2.0; };
    json out = UprightMetrics(tr, error, up);
    double ret = 0.0, pilco = 0.0;
    for (int k = 0; k < n; ++k) ret -= StageCost(tr.x[k], tr.u[k], tr.t[k]);
    for (int k = 1; k <= n; ++k) pilco += CartDoublePendulumPilcoCost(tr.x[k]);
    out["return"] = ret;
    out["pilco_cost"] = n > 0 ? json(pilco / n) : json(nullptr);
    return out;
  }

 private:
  CartDoublePendulumParams params_;
};

EnvDefaults CartDoublePendulum::defaults() const {
  EnvDefaults d;
  d.noise = 0.0;
  // CEM as the benchmark definition measured it with the true model (500 × 30, 5 iterations,
  // warm start): random shooting does not hold the simpler cart-pole either.
  d.planner = PlannerOptions::Kind::kCem;
  d.random_shooting = RandomShooting(500, 30);
  d.cem = CemPlanner(500, 30, 5);
  // iLQR with horizon 40 and one iteration per act, RK4 rollouts: Euler at dt 0.05 misstates the
  // 10.4 rad/s mode (|1 + iω·dt| = 1.13 per step) and holds the upright at no horizon tried.
  d.ilqr = IlqrPlanner(40, 1);
  d.ilqr->integrator = Integrator::kRk4;
  // The previous plan as a policy: open loop, the shifted nominal has fallen by the horizon's end.
  d.ilqr->ilqr.warm_start = IlqrOptions::WarmStart::kPolicy;
  // Degree 2 over the 9 variables with both angle pairs reduced (55 features before the
  // identities): a start, not a fit; the accelerations are rational in c₁, c₂, c₁₂.
  d.library_degree = 2;
  d.threshold = 0.05;
  d.refit_every = 10;
  d.refit_window = 400;
  d.min_samples = 100;
  d.offline_transitions = 100;
  d.mechanics = {{"coordinates", nlohmann::json::array({"x",
                                                        {{"cos", "cos_th1"}, {"sin", "sin_th1"}},
                                                        {{"cos", "cos_th2"}, {"sin", "sin_th2"}}})},
                 {"velocities", nlohmann::json::array({"xdot", "th1dot", "th2dot"})}};
  return d;
}

}  // namespace

double Environment::Clip(double u) const { return std::clamp(u, u_low(), u_high()); }

Eigen::VectorXd Environment::ObserveNoisy(const Eigen::VectorXd& x, double sigma, Rng* rng) const {
  Eigen::VectorXd o = Observe(x);
  if (sigma > 0.0) {
    for (Eigen::Index i = 0; i < o.size(); ++i) o(i) += sigma * rng->Normal();
  }
  return o;
}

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

CartpoleAccel CartpoleAcceleration(double xdot, double cos_th, double sin_th, double thdot,
                                   double u) {
  const double M = kCartMass, m = kPoleMass, l = kPoleLength, g = kCartG, b = kCartFriction;
  const double c2 = cos_th * cos_th, w2 = thdot * thdot;
  CartpoleAccel a;
  a.xddot = (2.0 * m * l * w2 * sin_th + 3.0 * m * g * sin_th * cos_th + 4.0 * u - 4.0 * b * xdot) /
            (4.0 * (M + m) - 3.0 * m * c2);
  a.thddot = (-3.0 * m * l * w2 * sin_th * cos_th - 6.0 * (M + m) * g * sin_th -
              6.0 * (u - b * xdot) * cos_th) /
             (4.0 * l * (M + m) - 3.0 * m * l * c2);
  return a;
}

CartDoublePendulumAccel CartDoublePendulumAcceleration(double xdot, double c1, double s1, double c2,
                                                       double s2, double th1dot, double th2dot,
                                                       double u, double b) {
  const double s12 = s1 * c2 - c1 * s2;  // sin(θ₁ − θ₂)
  const Eigen::Matrix3d m = CdpMassMatrix(c1, s1, c2, s2);
  const double w1 = th1dot * th1dot, w2 = th2dot * th2dot;
  const Eigen::Vector3d r(u - b * xdot + kCdpA1 * w1 * s1 + kCdpA2 * w2 * s2,
                          -kCdpA1 * kCdpG * s1 - kCdpK * w2 * s12,
                          -kCdpA2 * kCdpG * s2 + kCdpK * w1 * s12);
  // M is symmetric positive definite for every angle (the links' kinetic energy).
  const Eigen::Vector3d q = m.llt().solve(r);
  return {q(0), q(1), q(2)};
}

double CartDoublePendulumPilcoCost(const Eigen::VectorXd& x) {
  const double s1 = std::sin(x(2)), c1 = std::cos(x(2)), s2 = std::sin(x(3)), c2 = std::cos(x(3));
  const double dx = x(0) + kCdpLink * (s1 + s2), dy = -kCdpLink * (c1 + c2) - 2.0 * kCdpLink;
  return 1.0 - std::exp(-(dx * dx + dy * dy) / (2.0 * 0.5 * 0.5));
}

std::unique_ptr<Environment> MakeCartDoublePendulum(const CartDoublePendulumParams& params) {
  return std::make_unique<CartDoublePendulum>(params);
}

double GymNormalize(double a) {
  const double m = 2.0 * M_PI;
  double r = std::fmod(a + M_PI, m);
  if (r != 0.0 && r < 0.0) r += m;  // Python's % takes the divisor's sign
  return r - M_PI;
}

std::unique_ptr<Environment> MakePendulum(const PendulumParams& params) {
  return std::make_unique<Pendulum>(params);
}

std::unique_ptr<Environment> MakeEnvironment(const std::string& name) {
  if (name == "pendulum") return std::make_unique<Pendulum>(PendulumParams{});
  if (name == "oscillator") return std::make_unique<Oscillator>();
  if (name == "gym-pendulum") return std::make_unique<GymPendulum>();
  if (name == "cartpole") return std::make_unique<Cartpole>();
  if (name == "cart-double-pendulum") {
    return std::make_unique<CartDoublePendulum>(CartDoublePendulumParams{});
  }
  throw std::invalid_argument(
      "unknown environment '" + name +
      "'; expected one of: pendulum, oscillator, gym-pendulum, cartpole, cart-double-pendulum");
}

const std::vector<std::string>& EnvironmentNames() {
  static const std::vector<std::string> names = {"pendulum", "oscillator", "gym-pendulum",
                                                 "cartpole", "cart-double-pendulum"};
  return names;
}

}  // namespace sindyrl
