// The simulators against known answers: conservation, RK4 order, the parameter schedule,
// Gymnasium's clipping and reward, seeding, metrics and the oracle's RHS.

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
  CHECK_THROWS_WITH(MakeEnvironment("cartpole"),
                    Catch::Contains("cartpole") && Catch::Contains("gym-pendulum"));
}
