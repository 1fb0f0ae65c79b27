// PILCO's cart-double-pendulum swing-up: M(q)·q̈ = r, RK4 at dt 0.05, |u| ≤ 20 N.

#include <algorithm>
#include <cmath>

#include "names.hpp"
#include "shared.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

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
  std::string name() const override { return names::kCartDoublePendulum; }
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
    return Rk4(f, y0, t, dt(), envs::kSubsteps);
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

  ControlProblem Problem() const override {
    ControlProblem p;
    p.dt = dt();
    p.u_low = Eigen::VectorXd::Constant(1, -kCdpForce);
    p.u_high = Eigen::VectorXd::Constant(1, kCdpForce);
    p.angles = {AnglePair{2, 3}, AnglePair{4, 5}};
    std::vector<CostTerm> terms;
    for (int c : {2, 4}) terms.push_back(envs::AngleTerm(c, M_PI, 1.0));
    const std::pair<int, double> kStateWeights[] = {{0, 1.0}, {1, 0.3}, {6, 0.05}, {7, 0.05}};
    for (const auto& [index, weight] : kStateWeights) {
      terms.push_back(envs::StateTerm(index, weight));
    }
    terms.push_back(envs::ActionTerm(1e-4));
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
    json out = envs::UprightMetrics(tr, error, up);
    double pilco = 0.0;
    for (int k = 1; k <= n; ++k) pilco += CartDoublePendulumPilcoCost(tr.x[k]);
    out["return"] = envs::Return(*this, tr);
    out["pilco_cost"] = n > 0 ? json(pilco / n) : json(nullptr);
    return out;
  }
  // The cart within ±1 m, both angles anywhere, speeds as a swing-up meets them.
  std::vector<std::pair<double, double>> fit_box() const override {
    return {{-1.0, 1.0}, {-1.5, 1.5}, {-M_PI, M_PI}, {-M_PI, M_PI}, {-4.0, 4.0}, {-4.0, 4.0}};
  }
  EnvReport report() const override {
    EnvReport r;
    r.label = names::kCartDoublePendulum;
    return r;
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
  d.random_shooting = envs::RandomShooting(500, 30);
  d.cem = envs::CemPlanner(500, 30, 5);
  // iLQR with horizon 40 and one iteration per act, RK4 rollouts: Euler at dt 0.05 misstates the
  // 10.4 rad/s mode (|1 + iω·dt| = 1.13 per step) and holds the upright at no horizon tried.
  d.ilqr = envs::IlqrPlanner(40, 1);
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

std::unique_ptr<Environment> MakeCartDoublePendulum(const CartDoublePendulumParams& params) {
  return std::make_unique<CartDoublePendulum>(params);
}

// The registry's entry (registry.cpp).
namespace envs {
std::unique_ptr<Environment> MakeDefaultCartDoublePendulum() {
  return MakeCartDoublePendulum(CartDoublePendulumParams{});
}
}  // namespace envs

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

}  // namespace sindyrl
