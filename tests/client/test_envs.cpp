// The simulators against known answers: conservation, RK4 order, the parameter schedule,
// Gymnasium's clipping and reward, seeding, metrics and the oracle's RHS.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "envs.hpp"

using namespace sindyrl;

namespace {

double Energy(const Eigen::VectorXd& x, double g) { return 0.5 * x(1) * x(1) - g * std::cos(x(0)); }

Eigen::VectorXd State(double a, double b) {
  Eigen::VectorXd x(2);
  x << a, b;
  return x;
}

}  // namespace

TEST_CASE("pendulum conserves energy without friction or torque", "[envs]") {
  const auto env = MakePendulum({9.81, 0.0});
  Eigen::VectorXd x = State(2.5, 0.3);  // a large swing: strongly nonlinear
  const double e0 = Energy(x, 9.81);
  double drift = 0.0;
  for (int k = 0; k < 4000; ++k) {  // 200 s
    x = env->Step(x, 0.0, k * env->dt());
    drift = std::max(drift, std::abs(Energy(x, 9.81) - e0));
  }
  // RK4 with h = 0.0125 s: O(h⁴) global error, measured 6.5e-6 after 200 s on this swing
  // (|E| ≈ 8); explicit Euler at the same step would drift by order 1.
  CHECK(drift < 2e-5);
  CHECK(drift > 0.0);  // it is a numerical integrator, not an exact flow

  // Friction takes energy out; so must the simulator.
  const auto damped = MakePendulum({9.81, 0.1});
  Eigen::VectorXd y = State(2.5, 0.3);
  for (int k = 0; k < 100; ++k) y = damped->Step(y, 0.0, k * damped->dt());
  CHECK(Energy(y, 9.81) < e0 - 0.5);
}

TEST_CASE("RK4 converges at fourth order on the harmonic oscillator", "[envs]") {
  auto f = [](double, const Eigen::Vector2d& y) { return Eigen::Vector2d(y(1), -y(0)); };
  auto error = [&](int substeps) {
    const Eigen::Vector2d y = Rk4(f, Eigen::Vector2d(1.0, 0.0), 0.0, 1.0, substeps);
    return std::hypot(y(0) - std::cos(1.0), y(1) + std::sin(1.0));
  };
  const double ratio = error(4) / error(8);
  CHECK(ratio == Approx(16.0).epsilon(0.05));
  CHECK(error(4) < 1e-4);
}

TEST_CASE("oscillator schedule at the phase boundaries", "[envs]") {
  CHECK(OscillatorOmega2(0.0) == 1.0);
  CHECK(OscillatorGamma(0.0) == 0.5);
  CHECK(OscillatorOmega2(15.0) == 4.0);
  CHECK(OscillatorGamma(15.0) == Approx(0.1).margin(1e-15));
  CHECK(OscillatorOmega2(30.0) == 2.0);
  CHECK(OscillatorGamma(30.0) == 0.3);
  CHECK(OscillatorOmega2(1000.0) == 2.0);
  // Mid-phase: s(1/2) = 1/2.
  CHECK(OscillatorOmega2(7.5) == Approx(2.5));
  CHECK(OscillatorGamma(7.5) == Approx(0.3));
  CHECK(OscillatorOmega2(22.5) == Approx(3.0));
  CHECK(OscillatorGamma(22.5) == Approx(0.2));
  CHECK(Smoothstep(0.0) == 0.0);
  CHECK(Smoothstep(1.0) == 1.0);
  CHECK(Smoothstep(0.25) == Approx(3 * 0.0625 - 2 * 0.015625));
}

TEST_CASE("oscillator schedule is continuous and flat at the boundaries", "[envs]") {
  const double eps = 1e-7;
  for (double b : {15.0, 30.0}) {
    CAPTURE(b);
    CHECK(OscillatorOmega2(b - eps) == Approx(OscillatorOmega2(b)).margin(1e-9));
    CHECK(OscillatorGamma(b - eps) == Approx(OscillatorGamma(b)).margin(1e-9));
    // The smoothstep has zero slope at both ends, so the schedule is C¹ across phases.
    const double h = 1e-4;
    CHECK((OscillatorOmega2(b + h) - OscillatorOmega2(b - h)) / (2 * h) == Approx(0).margin(1e-3));
    CHECK((OscillatorGamma(b + h) - OscillatorGamma(b - h)) / (2 * h) == Approx(0).margin(1e-3));
  }
  // No jump anywhere on a fine grid.
  double worst = 0;
  for (int i = 1; i <= 40000; ++i) {
    const double t0 = (i - 1) * 1e-3, t1 = i * 1e-3;
    worst = std::max(worst, std::abs(OscillatorOmega2(t1) - OscillatorOmega2(t0)));
    worst = std::max(worst, std::abs(OscillatorGamma(t1) - OscillatorGamma(t0)));
  }
  CHECK(worst < 1e-3);
}

TEST_CASE("oscillator step evaluates the parameters at each RK4 stage's time", "[envs]") {
  const auto env = MakeEnvironment("oscillator");
  // Across the fastest-changing part of the schedule, against a 1000-substep reference.
  const Eigen::VectorXd x = State(0.7, -0.4);
  const double t = 7.5, u = 1.3;
  auto rhs = [&](double s, const Eigen::Vector2d& y) {
    return Eigen::Vector2d(y(1), -OscillatorOmega2(s) * y(0) - OscillatorGamma(s) * y(1) + u);
  };
  const Eigen::Vector2d fine = Rk4(rhs, Eigen::Vector2d(0.7, -0.4), t, 0.05, 1000);
  const Eigen::VectorXd got = env->Step(x, u, t);
  CHECK((got - Eigen::VectorXd(fine)).norm() < 1e-10);
  // Parameters frozen at the step's start are measurably different.
  auto frozen = [&](double, const Eigen::Vector2d& y) {
    return Eigen::Vector2d(y(1), -OscillatorOmega2(t) * y(0) - OscillatorGamma(t) * y(1) + u);
  };
  const Eigen::Vector2d stale = Rk4(frozen, Eigen::Vector2d(0.7, -0.4), t, 0.05, 4);
  CHECK((got - Eigen::VectorXd(stale)).norm() > 1e-6);
}

TEST_CASE("gym-pendulum clips speed and torque and rewards the state before the step", "[envs]") {
  const auto env = MakeEnvironment("gym-pendulum");
  CHECK(env->Clip(5.0) == 2.0);
  CHECK(env->Clip(-7.0) == -2.0);
  CHECK(env->Clip(1.5) == 1.5);
  CHECK(env->episode_steps() == 200);

  // θ̇' = 7.9 + (15·sin(π/2) + 3·2)·0.05 = 8.95 → 8; θ' = θ + 8·0.05.
  const Eigen::VectorXd next = env->Step(State(M_PI / 2, 7.9), 2.0, 0.0);
  CHECK(next(1) == 8.0);
  CHECK(next(0) == Approx(M_PI / 2 + 0.4));
  const Eigen::VectorXd back = env->Step(State(-M_PI / 2, -7.9), -2.0, 0.0);
  CHECK(back(1) == -8.0);
  // Below the clip: plain semi-implicit Euler.
  const Eigen::VectorXd slow = env->Step(State(0.3, 1.0), 0.5, 0.0);
  const double w = 1.0 + (15.0 * std::sin(0.3) + 3.0 * 0.5) * 0.05;
  CHECK(slow(1) == Approx(w));
  CHECK(slow(0) == Approx(0.3 + w * 0.05));

  // r = −(normalize(θ)² + 0.1·θ̇² + 0.001·u²).
  const auto extras = env->Extras(State(3.0, 7.9), 2.0, 0.0);
  REQUIRE(extras.size() == 1);
  CHECK(*extras[0] == Approx(-(9.0 + 0.1 * 62.41 + 0.004)));
  const auto wrapped = env->Extras(State(1.5 * M_PI, 0.0), 0.0, 0.0);
  CHECK(*wrapped[0] == Approx(-(M_PI * M_PI / 4)));
  CHECK_FALSE(env->Extras(State(0, 0), std::nullopt, 0.0)[0].has_value());
}

TEST_CASE("Gymnasium's angle normalisation", "[envs]") {
  CHECK(GymNormalize(0.0) == 0.0);
  CHECK(GymNormalize(M_PI) == Approx(-M_PI));  // [−π, π): π maps to −π
  CHECK(GymNormalize(-M_PI) == Approx(-M_PI));
  CHECK(GymNormalize(3.0 * M_PI / 2) == Approx(-M_PI / 2));
  CHECK(GymNormalize(-3.0 * M_PI / 2) == Approx(M_PI / 2));
  CHECK(GymNormalize(7.0) == Approx(7.0 - 2 * M_PI));
  CHECK(GymNormalize(-7.0) == Approx(-7.0 + 2 * M_PI));
}

TEST_CASE("initial states come first from the seed, then observation noise", "[envs]") {
  const auto pendulum = MakeEnvironment("pendulum");
  Rng a(42), b(42);
  const Eigen::VectorXd x = pendulum->InitialState(&a);
  CHECK(x(0) == b.Uniform(-0.2, 0.2));
  CHECK(x(1) == b.Uniform(-0.2, 0.2));
  const Eigen::VectorXd o = pendulum->ObserveNoisy(x, 0.01, &a);
  CHECK(o(0) == std::cos(x(0)) + 0.01 * b.Normal());
  CHECK(o(1) == std::sin(x(0)) + 0.01 * b.Normal());
  CHECK(o(2) == x(1) + 0.01 * b.Normal());
  // σ = 0 observes exactly and draws nothing.
  const Eigen::VectorXd clean = pendulum->ObserveNoisy(x, 0.0, &a);
  CHECK(clean == pendulum->Observe(x));
  CHECK(a.NextU64() == b.NextU64());

  const auto osc = MakeEnvironment("oscillator");
  Rng c(7), d(7);
  const Eigen::VectorXd p = osc->InitialState(&c);
  CHECK(p(0) == d.Uniform(-0.1, 0.1));
  CHECK(p(1) == 0.0);
  CHECK(std::abs(p(0)) < 0.1);

  const auto gym = MakeEnvironment("gym-pendulum");
  for (uint64_t s = 0; s < 50; ++s) {
    Rng r(s);
    const Eigen::VectorXd g = gym->InitialState(&r);
    CHECK(std::abs(g(0)) <= M_PI);
    CHECK(std::abs(g(1)) <= 1.0);
  }
}

TEST_CASE("episode metrics follow the spec", "[envs]") {
  SECTION("pendulum: success and the first upright step") {
    const auto env = MakeEnvironment("pendulum");
    Trajectory tr;
    const int n = 400;
    for (int k = 0; k <= n; ++k) {
      tr.t.push_back(k * 0.05);
      // Down until step 250, then within 0.2 rad of upright (θ near 3π: continuous θ).
      tr.x.push_back(State(k < 250 ? 0.1 : 3 * M_PI + 0.2 * (k % 2 ? 1 : -1), 0.0));
      if (k < n) tr.u.push_back(0.0);
    }
    auto m = env->Metrics(tr);
    CHECK(m["success"] == true);
    CHECK(m["upright_from_step"] == 250);
    CHECK(m["last100_max_error"].get<double>() == Approx(0.2));
    // One bad state among the last 100 fails the episode and moves the first upright step.
    tr.x[350](0) = M_PI + 0.31;
    m = env->Metrics(tr);
    CHECK(m["success"] == false);
    CHECK(m["upright_from_step"] == 351);
    tr.x[n](0) = 0.0;
    m = env->Metrics(tr);
    CHECK(m["upright_from_step"].is_null());
  }
  SECTION("oscillator: tracking MSE over the states after each action") {
    const auto env = MakeEnvironment("oscillator");
    Trajectory tr;
    for (int k = 0; k <= 4; ++k) {
      const double t = k * 0.05;
      tr.t.push_back(t);
      tr.x.push_back(State(OscillatorReference(t) + (k == 0 ? 100.0 : 0.5 * k), 0.0));
      if (k < 4) tr.u.push_back(1.0);
    }
    // x_0 is not scored: (0.25 + 1 + 2.25 + 4) / 4.
    CHECK(env->Metrics(tr)["tracking_mse"].get<double>() == Approx(7.5 / 4));
  }
  SECTION("gym-pendulum: return is the sum of the step rewards") {
    const auto env = MakeEnvironment("gym-pendulum");
    Trajectory tr;
    tr.t = {0.0, 0.05, 0.1};
    tr.x = {State(1.0, 2.0), State(-0.5, 1.0), State(0, 0)};
    tr.u = {2.0, -1.0};
    const double expect = -(1.0 + 0.4 + 0.004) - (0.25 + 0.1 + 0.001);
    CHECK(env->Metrics(tr)["return"].get<double>() == Approx(expect));
  }
}

TEST_CASE("the oracle's model is the true right-hand side", "[envs]") {
  Eigen::MatrixXd x(2, 3), u(2, 1), xdot;
  x << 0.6, 0.8, 1.5, -1.0, 0.0, -2.0;
  u << 0.7, -3.0;
  ModelScratch scratch;
  MakeEnvironment("pendulum")->TrueModel()->Derivative(x, u, 0.0, &xdot, &scratch);
  CHECK(xdot(0, 0) == Approx(-0.8 * 1.5));
  CHECK(xdot(0, 1) == Approx(0.6 * 1.5));
  CHECK(xdot(0, 2) == Approx(-0.1 * 1.5 - 9.81 * 0.8 + 0.7));
  CHECK(xdot(1, 2) == Approx(-0.1 * -2.0 - 3.0));

  MakeEnvironment("gym-pendulum")->TrueModel()->Derivative(x, u, 0.0, &xdot, &scratch);
  CHECK(xdot(0, 2) == Approx(15.0 * 0.8 + 3.0 * 0.7));

  Eigen::MatrixXd p(1, 2), q(1, 1);
  p << 0.5, -0.25;
  q << 1.0;
  MakeEnvironment("oscillator")->TrueModel()->Derivative(p, q, 20.0, &xdot, &scratch);
  CHECK(xdot(0, 0) == -0.25);
  CHECK(xdot(0, 1) == Approx(-OscillatorOmega2(20.0) * 0.5 + OscillatorGamma(20.0) * 0.25 + 1.0));
}

TEST_CASE("unknown environment names are refused with the list", "[envs]") {
  CHECK_THROWS_WITH(MakeEnvironment("moon"), Catch::Contains("'moon'") &&
                                                 Catch::Contains("gym-pendulum") &&
                                                 Catch::Contains("cartpole"));
}

TEST_CASE("cartpole: the RHS conserves energy up to the force's and the friction's work",
          "[envs][cartpole]") {
  // A uniform pole of length l hinged on the cart (θ = 0 hanging): E = ½(M+m)ẋ² + ½·m·l·ẋ·θ̇·cos θ
  // + m·l²·θ̇²/6 − m·g·(l/2)·cos θ, and dE/dt = (u − b·ẋ)·ẋ. A check of the two accelerations
  // that does not restate their formulas.
  const double M = 0.5, m = 0.5, l = 0.5, g = 9.82, b = 0.1;
  Rng rng(5);
  for (int i = 0; i < 200; ++i) {
    const double xd = rng.Uniform(-4, 4), th = rng.Uniform(-7, 7), thd = rng.Uniform(-12, 12);
    const double u = rng.Uniform(-10, 10);
    const CartpoleAccel a = CartpoleAcceleration(xd, std::cos(th), std::sin(th), thd, u);
    const double dE = (M + m) * xd * a.xddot +
                      0.5 * m * l *
                          (a.xddot * thd * std::cos(th) + xd * a.thddot * std::cos(th) -
                           xd * thd * thd * std::sin(th)) +
                      m * l * l / 3.0 * thd * a.thddot + m * g * (l / 2) * std::sin(th) * thd;
    CAPTURE(xd, th, thd, u);
    CHECK(dE == Approx((u - b * xd) * xd).margin(1e-9));
  }
}

TEST_CASE("cartpole: bounds, equilibria, the step and the observation", "[envs][cartpole]") {
  const auto env = MakeEnvironment("cartpole");
  CHECK(env->Clip(12.0) == 10.0);
  CHECK(env->Clip(-10.5) == -10.0);
  CHECK(env->episode_steps() == 400);
  CHECK(env->dt() == 0.05);
  CHECK(env->state_names() == std::vector<std::string>{"x", "x_dot", "theta", "theta_dot"});
  CHECK(env->observation_names() ==
        std::vector<std::string>{"x", "xdot", "cos_th", "sin_th", "thdot"});

  Eigen::VectorXd rest = Eigen::VectorXd::Zero(4);
  CHECK(env->Step(rest, 0.0, 0.0) == rest);  // hanging at rest stays there exactly
  // Upright is an unstable equilibrium: a small tilt grows, away from upright.
  Eigen::VectorXd up(4);
  up << 0, 0, M_PI + 1e-3, 0;
  Eigen::VectorXd y = up;
  for (int k = 0; k < 10; ++k) y = env->Step(y, 0.0, k * 0.05);
  CHECK(y(2) - M_PI > 10 * 1e-3);
  // A push moves the cart its way and swings a hanging pole the other way.
  const Eigen::VectorXd pushed = env->Step(rest, 10.0, 0.0);
  CHECK(pushed(1) > 0);
  CHECK(pushed(3) < 0);

  // RK4 with 4 substeps against 1000 substeps of the same RHS, from a fast state.
  Eigen::VectorXd x(4);
  x << 0.3, -1.0, 2.0, 6.0;
  using V4 = Eigen::Matrix<double, 4, 1>;
  auto f = [](double, const V4& s) {
    const CartpoleAccel a = CartpoleAcceleration(s(1), std::cos(s(2)), std::sin(s(2)), s(3), 3.0);
    return V4(s(1), a.xddot, s(3), a.thddot);
  };
  const V4 fine = Rk4(f, V4(x(0), x(1), x(2), x(3)), 0.0, 0.05, 1000);
  CHECK((env->Step(x, 3.0, 0.0) - Eigen::VectorXd(fine)).norm() < 1e-6);

  const Eigen::VectorXd o = env->Observe(x);
  REQUIRE(o.size() == 5);
  CHECK(o(0) == 0.3);
  CHECK(o(1) == -1.0);
  CHECK(o(2) == std::cos(2.0));
  CHECK(o(3) == std::sin(2.0));
  CHECK(o(4) == 6.0);

  // ℓ = wrap(θ − π)² + 0.1·x² + 0.01·θ̇² + 0.001·u².
  Eigen::VectorXd c(4);
  c << 2.0, 5.0, M_PI + 0.5, -3.0;
  CHECK(env->StageCost(c, 4.0, 0.0) == Approx(0.25 + 0.4 + 0.09 + 0.016));
  c(2) = -M_PI + 0.5;  // the same angle one turn lower
  CHECK(env->StageCost(c, 4.0, 0.0) == Approx(0.25 + 0.4 + 0.09 + 0.016));

  // Seeds: x, ẋ, θ, θ̇ each U(−0.1, 0.1), in that order.
  Rng a(3), b(3);
  const Eigen::VectorXd x0 = env->InitialState(&a);
  for (int i = 0; i < 4; ++i) CHECK(x0(i) == b.Uniform(-0.1, 0.1));
}

TEST_CASE("cartpole metrics: success needs the pole up and the cart on the track",
          "[envs][cartpole]") {
  const auto env = MakeEnvironment("cartpole");
  Trajectory tr;
  const int n = 400;
  auto state = [](double x, double th) {
    Eigen::VectorXd s(4);
    s << x, 0.0, th, 0.0;
    return s;
  };
  for (int k = 0; k <= n; ++k) {
    tr.t.push_back(k * 0.05);
    tr.x.push_back(k < 200 ? state(0.0, 0.1) : state(1.0, 3 * M_PI - 0.2));
    if (k < n) tr.u.push_back(1.0);
  }
  auto m = env->Metrics(tr);
  CHECK(m["success"] == true);
  CHECK(m["upright_from_step"] == 200);
  CHECK(m["last100_max_error"].get<double>() == Approx(0.2));
  // The return sums −ℓ over the states before each action.
  double ret = 0.0;
  for (int k = 0; k < n; ++k) ret -= env->StageCost(tr.x[k], 1.0, tr.t[k]);
  CHECK(m["return"].get<double>() == Approx(ret));
  // Off the track (|x| ≥ 2.4) at step 390: no success, and upright only from 391.
  tr.x[390](0) = 2.4;
  m = env->Metrics(tr);
  CHECK(m["success"] == false);
  CHECK(m["upright_from_step"] == 391);
}

TEST_CASE("cartpole: the oracle's model is the true RHS in observation coordinates",
          "[envs][cartpole]") {
  const auto env = MakeEnvironment("cartpole");
  Eigen::MatrixXd x(1, 5), u(1, 1), xdot;
  const double th = 2.5;
  x << 0.4, -0.7, std::cos(th), std::sin(th), 1.5;
  u << -6.0;
  ModelScratch scratch;
  env->TrueModel()->Derivative(x, u, 0.0, &xdot, &scratch);
  const CartpoleAccel a = CartpoleAcceleration(-0.7, std::cos(th), std::sin(th), 1.5, -6.0);
  CHECK(xdot(0, 0) == -0.7);
  CHECK(xdot(0, 1) == a.xddot);
  CHECK(xdot(0, 2) == Approx(-std::sin(th) * 1.5));
  CHECK(xdot(0, 3) == Approx(std::cos(th) * 1.5));
  CHECK(xdot(0, 4) == a.thddot);
  const ControlProblem p = env->Problem();
  REQUIRE(p.angles.size() == 1);
  CHECK(p.angles[0].cos_index == 2);
  CHECK(p.angles[0].sin_index == 3);
  // The planner's cost equals the environment's on the observation.
  Eigen::VectorXd s(4);
  s << 0.5, 1.0, 2.0, -2.0;
  CHECK(p.cost.Evaluate(env->Observe(s), Eigen::VectorXd::Constant(1, 3.0), 0.0) ==
        Approx(env->StageCost(s, 3.0, 0.0)));
}

namespace {

// The benchmark definition's energy of the cart-double-pendulum (true state x, ẋ, θ₁, θ₂, θ̇₁,
// θ̇₂): E = M_t·ẋ²/2 + (J₁·θ̇₁² + J₂·θ̇₂²)/2 + a₁·ẋ·θ̇₁·c₁ + a₂·ẋ·θ̇₂·c₂ + k·θ̇₁·θ̇₂·c₁₂ − G₁c₁ − G₂c₂.
constexpr double kMt = 1.5, kA1 = 0.45, kA2 = 0.15, kJ1 = 0.24, kJ2 = 0.06, kK = 0.09, kG = 9.82;

double CdpEnergy(const Eigen::VectorXd& s) {
  const double xd = s(1), w1 = s(4), w2 = s(5);
  const double c1 = std::cos(s(2)), c2 = std::cos(s(3)), c12 = std::cos(s(2) - s(3));
  return kMt * xd * xd / 2 + (kJ1 * w1 * w1 + kJ2 * w2 * w2) / 2 + kA1 * xd * w1 * c1 +
         kA2 * xd * w2 * c2 + kK * w1 * w2 * c12 - kA1 * kG * c1 - kA2 * kG * c2;
}

using V6 = Eigen::Matrix<double, 6, 1>;

// ṡ of the true state, from the accelerations every caller shares.
V6 CdpRhs(const V6& s, double u, double b) {
  const CartDoublePendulumAccel a = CartDoublePendulumAcceleration(
      s(1), std::cos(s(2)), std::sin(s(2)), std::cos(s(3)), std::sin(s(3)), s(4), s(5), u, b);
  V6 d;
  d << s(1), a.xddot, s(4), s(5), a.th1ddot, a.th2ddot;
  return d;
}

// Eigenvalues of ∂ṡ/∂s at s (u = 0, b = 0.1) by central differences.
Eigen::VectorXcd CdpLinearEigenvalues(const V6& s) {
  Eigen::Matrix<double, 6, 6> a;
  const double h = 1e-6;
  for (int j = 0; j < 6; ++j) {
    V6 e = V6::Zero();
    e(j) = h;
    a.col(j) = (CdpRhs(s + e, 0.0, 0.1) - CdpRhs(s - e, 0.0, 0.1)) / (2 * h);
  }
  return Eigen::EigenSolver<Eigen::Matrix<double, 6, 6>>(a).eigenvalues();
}

}  // namespace

TEST_CASE("cart-double-pendulum: the energy's rate is the force's and the friction's work",
          "[envs][cart-double-pendulum]") {
  // dE/dt along the accelerations, by the chain rule on the definition's E; it must equal
  // (u − b·ẋ)·ẋ at any state: a check of M(q)·q̈ = r that does not restate M or r.
  Rng rng(11);
  for (double b : {0.1, 0.0}) {
    for (int i = 0; i < 300; ++i) {
      const double xd = rng.Uniform(-4, 4), t1 = rng.Uniform(-7, 7), t2 = rng.Uniform(-7, 7);
      const double w1 = rng.Uniform(-15, 15), w2 = rng.Uniform(-15, 15), u = rng.Uniform(-20, 20);
      const double c1 = std::cos(t1), s1 = std::sin(t1), c2 = std::cos(t2), s2 = std::sin(t2);
      const double c12 = std::cos(t1 - t2), s12 = std::sin(t1 - t2);
      const CartDoublePendulumAccel a =
          CartDoublePendulumAcceleration(xd, c1, s1, c2, s2, w1, w2, u, b);
      const double dE =
          kMt * xd * a.xddot + kJ1 * w1 * a.th1ddot + kJ2 * w2 * a.th2ddot +
          kA1 * (a.xddot * w1 * c1 + xd * a.th1ddot * c1 - xd * w1 * w1 * s1) +
          kA2 * (a.xddot * w2 * c2 + xd * a.th2ddot * c2 - xd * w2 * w2 * s2) +
          kK * (a.th1ddot * w2 * c12 + w1 * a.th2ddot * c12 - w1 * w2 * (w1 - w2) * s12) +
          kA1 * kG * s1 * w1 + kA2 * kG * s2 * w2;
      CAPTURE(b, xd, t1, t2, w1, w2, u);
      CHECK(dE == Approx((u - b * xd) * xd).margin(1e-9));
    }
  }
}

TEST_CASE("cart-double-pendulum: without friction or force the simulator keeps the energy",
          "[envs][cart-double-pendulum]") {
  const auto env = MakeCartDoublePendulum({0.0});
  V6 start;
  start << 0.0, 0.2, 1.0, 0.5, 1.0, -1.0;  // both links swinging, the outer to 13 rad/s: chaotic
  const double e0 = CdpEnergy(Eigen::VectorXd(start));
  Eigen::VectorXd x = start;
  V6 fine = start;
  auto f = [](double, const V6& y) { return CdpRhs(y, 0.0, 0.0); };
  double drift = 0.0, fine_drift = 0.0;
  for (int k = 0; k < 400; ++k) {  // one episode
    x = env->Step(x, 0.0, k * env->dt());
    fine = Rk4(f, fine, k * 0.05, 0.05, 16);
    drift = std::max(drift, std::abs(CdpEnergy(x) - e0));
    fine_drift = std::max(fine_drift, std::abs(CdpEnergy(Eigen::VectorXd(fine)) - e0));
  }
  CAPTURE(e0, drift, fine_drift);
  // RK4's error, not the model's: measured 1.4e-3 at 4 substeps (|E| ≈ 3.6) and 1.5e-6 at 16,
  // the h⁴ of the method; a wrong acceleration would not shrink with the step.
  CHECK(drift < 3e-3);
  CHECK(drift > 0.0);
  CHECK(fine_drift < drift / 200);

  // The environment the daemon sees has b = 0.1: friction takes energy out of the same swing.
  const auto damped = MakeEnvironment("cart-double-pendulum");
  Eigen::VectorXd y = start;
  for (int k = 0; k < 400; ++k) y = damped->Step(y, 0.0, k * damped->dt());
  CHECK(CdpEnergy(y) < e0 - 0.1);
}

TEST_CASE("cart-double-pendulum: the linearization's modes at hanging and upright",
          "[envs][cart-double-pendulum]") {
  // Hanging: two oscillations of 4.708 and 10.429 rad/s (lightly damped through the cart).
  std::vector<double> freq;
  for (const auto& ev : CdpLinearEigenvalues(V6::Zero())) {
    if (ev.imag() > 1e-6) freq.push_back(ev.imag());
    CHECK(ev.real() <= 1e-9);
  }
  std::sort(freq.begin(), freq.end());
  REQUIRE(freq.size() == 2);
  CHECK(freq[0] == Approx(4.708).margin(5e-4));
  CHECK(freq[1] == Approx(10.429).margin(5e-4));

  // Upright: two real unstable modes, +10.41 and +4.68 s⁻¹.
  V6 up;
  up << 0, 0, M_PI, M_PI, 0, 0;
  std::vector<double> unstable;
  for (const auto& ev : CdpLinearEigenvalues(up)) {
    if (ev.real() > 1e-6) {
      CHECK(std::abs(ev.imag()) < 1e-9);
      unstable.push_back(ev.real());
    }
  }
  std::sort(unstable.begin(), unstable.end());
  REQUIRE(unstable.size() == 2);
  CHECK(unstable[0] == Approx(4.68).margin(5e-3));
  CHECK(unstable[1] == Approx(10.41).margin(5e-3));
  // The fast one grows exp(10.41·0.05) = 1.68× per control step.
  CHECK(std::exp(unstable[1] * 0.05) == Approx(1.68).margin(5e-3));
}

TEST_CASE("cart-double-pendulum: bounds, the step, the observation, the cost and the draw",
          "[envs][cart-double-pendulum]") {
  const auto env = MakeEnvironment("cart-double-pendulum");
  CHECK(env->Clip(25.0) == 20.0);
  CHECK(env->Clip(-20.5) == -20.0);
  CHECK(env->episode_steps() == 400);
  CHECK(env->dt() == 0.05);
  CHECK(env->state_names() ==
        std::vector<std::string>{"x", "x_dot", "theta1", "theta2", "theta1_dot", "theta2_dot"});
  CHECK(env->observation_names() == std::vector<std::string>{"x", "xdot", "cos_th1", "sin_th1",
                                                             "cos_th2", "sin_th2", "th1dot",
                                                             "th2dot"});
  Eigen::VectorXd rest = Eigen::VectorXd::Zero(6);
  CHECK(env->Step(rest, 0.0, 0.0) == rest);
  // A push moves the cart its way and swings the hanging links the other way.
  const Eigen::VectorXd pushed = env->Step(rest, 20.0, 0.0);
  CHECK(pushed(1) > 0);
  CHECK(pushed(4) < 0);

  // RK4 with 4 substeps (zero-order hold) against 1000 substeps of the same RHS.
  V6 s;
  s << 0.3, -1.0, 2.0, -0.5, 4.0, -3.0;
  auto f = [](double, const V6& y) { return CdpRhs(y, 7.0, 0.1); };
  const V6 fine = Rk4(f, s, 0.0, 0.05, 1000);
  CHECK((env->Step(Eigen::VectorXd(s), 7.0, 0.0) - Eigen::VectorXd(fine)).norm() < 1e-5);
  CHECK(env->Step(Eigen::VectorXd(s), 7.0, 0.0) == Eigen::VectorXd(Rk4(f, s, 0.0, 0.05, 4)));

  const Eigen::VectorXd o = env->Observe(Eigen::VectorXd(s));
  REQUIRE(o.size() == 8);
  Eigen::VectorXd want(8);
  want << 0.3, -1.0, std::cos(2.0), std::sin(2.0), std::cos(-0.5), std::sin(-0.5), 4.0, -3.0;
  CHECK(o == want);

  // ℓ = wrap(θ₁ − π)² + wrap(θ₂ − π)² + x² + 0.3·ẋ² + 0.05·(θ̇₁² + θ̇₂²) + 1e-4·u².
  Eigen::VectorXd c(6);
  c << 2.0, 1.0, M_PI + 0.5, -M_PI - 0.25, -2.0, 4.0;
  const double cost = 0.25 + 0.0625 + 4.0 + 0.3 + 0.05 * 20.0 + 1e-4 * 100.0;
  CHECK(env->StageCost(c, 10.0, 0.0) == Approx(cost));
  c(2) += 2 * M_PI;  // one turn more: the same cost
  CHECK(env->StageCost(c, 10.0, 0.0) == Approx(cost));

  // The draw: independent normals in state order, σ = 0.1, 0.1, 0.01, 0.01, 0.1, 0.1.
  Rng a(3), b(3);
  const Eigen::VectorXd x0 = env->InitialState(&a);
  const double sd[6] = {0.1, 0.1, 0.01, 0.01, 0.1, 0.1};
  for (int i = 0; i < 6; ++i) CHECK(x0(i) == b.Normal(0.0, sd[i]));
}

TEST_CASE("cart-double-pendulum metrics: both links up, the cart on the track, PILCO's cost",
          "[envs][cart-double-pendulum]") {
  const auto env = MakeEnvironment("cart-double-pendulum");
  // PILCO's cost: 0 at the upright tip, 1 − exp(−d²/0.5) elsewhere (hanging: d = 2.4).
  Eigen::VectorXd s = Eigen::VectorXd::Zero(6);
  CHECK(CartDoublePendulumPilcoCost(s) == Approx(1.0 - std::exp(-2.4 * 2.4 / 0.5)));
  s(2) = s(3) = M_PI;
  CHECK(CartDoublePendulumPilcoCost(s) == Approx(0.0).margin(1e-15));
  s(0) = 0.3;  // the cart off centre moves the tip away from (0, 1.2)
  CHECK(CartDoublePendulumPilcoCost(s) == Approx(1.0 - std::exp(-0.09 / 0.5)));

  Trajectory tr;
  const int n = 400;
  auto state = [](double x, double t1, double t2) {
    Eigen::VectorXd v = Eigen::VectorXd::Zero(6);
    v << x, 0.0, t1, t2, 0.0, 0.0;
    return v;
  };
  for (int k = 0; k <= n; ++k) {
    tr.t.push_back(k * 0.05);
    tr.x.push_back(k < 200 ? state(0.0, 0.1, 0.0) : state(1.5, M_PI - 0.2, -M_PI + 0.1));
    if (k < n) tr.u.push_back(2.0);
  }
  auto m = env->Metrics(tr);
  CHECK(m["success"] == true);
  CHECK(m["upright_from_step"] == 200);
  CHECK(m["last100_max_error"].get<double>() == Approx(0.2));
  double ret = 0.0, pilco = 0.0;
  for (int k = 0; k < n; ++k) ret -= env->StageCost(tr.x[k], 2.0, tr.t[k]);
  for (int k = 1; k <= n; ++k) pilco += CartDoublePendulumPilcoCost(tr.x[k]);
  CHECK(m["return"].get<double>() == Approx(ret));
  CHECK(m["pilco_cost"].get<double>() == Approx(pilco / n));
  // One link down at step 390, then the cart past 2.0 at step 395: no success, up from 396.
  tr.x[390](3) = 0.0;
  tr.x[395](0) = -2.0;
  m = env->Metrics(tr);
  CHECK(m["success"] == false);
  CHECK(m["upright_from_step"] == 396);
}

TEST_CASE("cart-double-pendulum: the oracle's model is the simulator's RHS at the observation",
          "[envs][cart-double-pendulum]") {
  const auto env = MakeEnvironment("cart-double-pendulum");
  V6 s;
  s << 0.4, -0.7, 2.5, -1.0, 1.5, -2.5;
  const Eigen::VectorXd o = env->Observe(Eigen::VectorXd(s));
  Eigen::MatrixXd x = o.transpose(), u(1, 1), xdot;
  u << -6.0;
  ModelScratch scratch;
  env->TrueModel()->Derivative(x, u, 0.0, &xdot, &scratch);
  const V6 d = CdpRhs(s, -6.0, 0.1);
  CHECK(xdot(0, 0) == d(0));
  CHECK(xdot(0, 1) == Approx(d(1)).epsilon(1e-12));
  CHECK(xdot(0, 2) == Approx(-std::sin(2.5) * 1.5));
  CHECK(xdot(0, 3) == Approx(std::cos(2.5) * 1.5));
  CHECK(xdot(0, 4) == Approx(-std::sin(-1.0) * -2.5));
  CHECK(xdot(0, 5) == Approx(std::cos(-1.0) * -2.5));
  CHECK(xdot(0, 6) == Approx(d(4)).epsilon(1e-12));
  CHECK(xdot(0, 7) == Approx(d(5)).epsilon(1e-12));
  const ControlProblem p = env->Problem();
  REQUIRE(p.angles.size() == 2);
  CHECK(p.angles[0].cos_index == 2);
  CHECK(p.angles[0].sin_index == 3);
  CHECK(p.angles[1].cos_index == 4);
  CHECK(p.angles[1].sin_index == 5);
  // The planner's cost equals the environment's on the observation, off the targets.
  Eigen::VectorXd c(6);
  c << 0.5, 1.0, 2.0, -2.0, 3.0, -1.0;
  CHECK(p.cost.Evaluate(env->Observe(c), Eigen::VectorXd::Constant(1, 3.0), 0.0) ==
        Approx(env->StageCost(c, 3.0, 0.0)));
}

TEST_CASE("the oracle's exact Jacobians against central differences of its RHS", "[envs]") {
  // (env, a state in observation coordinates, an action, a time)
  const std::vector<std::pair<std::string, std::vector<double>>> cases = {
      {"pendulum", {0.6, 0.8, 1.5}},
      {"gym-pendulum", {-0.28, 0.96, -2.0}},
      {"oscillator", {0.5, -0.25}},
      {"cartpole", {0.3, -0.7, std::cos(2.0), std::sin(2.0), 1.3}},
      // Off the unit circle, as an RK4 stage's state is: the Jacobian is of the RHS as computed.
      {"cart-double-pendulum",
       {0.3, -0.7, 0.95 * std::cos(2.3), 1.02 * std::sin(2.3), std::cos(-0.8), std::sin(-0.8), 1.3,
        -2.1}},
  };
  for (const auto& [name, values] : cases) {
    CAPTURE(name);
    const auto model = MakeEnvironment(name)->TrueModel();
    const Eigen::VectorXd x =
        Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
    const Eigen::VectorXd u = Eigen::VectorXd::Constant(1, 0.7);
    const double t = 12.5;
    Eigen::MatrixXd a, b;
    model->Jacobian(x, u, t, &a, &b);
    REQUIRE(a.rows() == x.size());
    REQUIRE(a.cols() == x.size());
    REQUIRE(b.rows() == x.size());
    REQUIRE(b.cols() == 1);
    ModelScratch scratch;
    const auto f = [&](const Eigen::VectorXd& xv, const Eigen::VectorXd& uv) {
      Eigen::MatrixXd out;
      model->Derivative(xv.transpose(), uv.transpose(), t, &out, &scratch);
      return Eigen::VectorXd(out.row(0).transpose());
    };
    const double h = 1e-6;
    for (Eigen::Index j = 0; j <= x.size(); ++j) {
      CAPTURE(j);
      Eigen::VectorXd xp = x, xm = x, up = u, um = u;
      if (j < x.size()) {
        xp(j) += h;
        xm(j) -= h;
      } else {
        up(0) += h;
        um(0) -= h;
      }
      const Eigen::VectorXd d = (f(xp, up) - f(xm, um)) / (2 * h);
      const Eigen::VectorXd exact =
          j < x.size() ? Eigen::VectorXd(a.col(j)) : Eigen::VectorXd(b.col(0));
      for (Eigen::Index i = 0; i < x.size(); ++i) {
        CAPTURE(i);
        CHECK(exact(i) == Approx(d(i)).margin(1e-6).epsilon(1e-6));
      }
    }
  }
}
