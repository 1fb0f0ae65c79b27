// PILCO's cart-pole swing-up: RK4 at dt 0.05, |u| ≤ 10 N, the track ±2.4 m.

#include <algorithm>
#include <cmath>

#include "mechanics/mechanics.hpp"
#include "names.hpp"
#include "shared.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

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
  std::string name() const override { return names::kCartpole; }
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
    return Rk4(f, V4(x(0), x(1), x(2), x(3)), t, dt(), envs::kSubsteps);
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

  ControlProblem Problem() const override {
    ControlProblem p;
    p.dt = dt();
    p.u_low = Eigen::VectorXd::Constant(1, -kCartForce);
    p.u_high = Eigen::VectorXd::Constant(1, kCartForce);
    p.angles = {AnglePair{2, 3}};
    p.cost = Cost({envs::AngleTerm(2, M_PI, 1.0), envs::StateTerm(0, 0.1), envs::StateTerm(4, 0.01),
                   envs::ActionTerm(0.001)});
    return p;
  }
  ModelPtr TrueModel() const override { return std::make_shared<CartpoleModel>(); }

  // Over the states reached after each action, x_1..x_T, as for the pendulum; the return
  // sums −ℓ over the steps (the state before each action), as gym-pendulum's does.
  json Metrics(const Trajectory& tr) const override {
    auto error = [&](int k) { return std::abs(WrapAngle(tr.x[k](2) - M_PI)); };
    auto up = [&](int k) { return error(k) < 0.3 && std::abs(tr.x[k](0)) < 2.4; };
    json out = envs::UprightMetrics(tr, error, up);
    out["return"] = envs::Return(*this, tr);
    return out;
  }
  // The cart within ±1 m, the angle anywhere, speeds as a swing-up meets them.
  std::vector<std::pair<double, double>> fit_box() const override {
    return {{-1.0, 1.0}, {-1.5, 1.5}, {-M_PI, M_PI}, {-5.0, 5.0}};
  }
  EnvReport report() const override {
    EnvReport r;
    r.headline = EnvReport::Headline::kReturn;
    r.stays_upright = true;
    r.label = "cart-pole";
    return r;
  }
};

EnvDefaults Cartpole::defaults() const {
  EnvDefaults d;
  d.noise = 0.0;
  d.planner = PlannerOptions::Kind::kCem;
  d.random_shooting = envs::RandomShooting(500, 30);
  // 10 iterations from a narrow start (10% of the force range), no smoothing: the wide default
  // start returns noisy first actions that shake the pole out of the success band.
  d.cem = envs::CemPlanner(300, 30, 10);
  d.cem.cem.init_std = 0.1;
  d.cem.cem.alpha = 0.0;
  // The previous plan as a policy (chosen on seeds 100–104: with SINDy 5/5 upright from step
  // 63–159 at 20 × 3, 5/5 from 116–184 with the open-loop shift, 4/5 at 15 × 3 and 30 × 3).
  d.ilqr = envs::IlqrPlanner(20, 3);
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
  d.dyna_model = {{"form", ModelFormName(ModelForm::kMassMatrix)}, {"derivative", "midpoint"}};
  return d;
}

}  // namespace

// The registry's entry (registry.cpp).
namespace envs {
std::unique_ptr<Environment> MakeCartpole() { return std::make_unique<Cartpole>(); }
}  // namespace envs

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

}  // namespace sindyrl
