#pragma once
// The true cart-pole for the mass-matrix tests on a daemon: PILCO's cart-pole as
// client/envs/cartpole.cpp simulates it, observed as (x, ẋ, cos θ, sin θ, θ̇), and random
// transitions of it.

#include <array>
#include <cmath>
#include <random>

#include "daemon.hpp"

namespace sindyrl_test::cartpole {

// M = m = l = 0.5, g = 9.82, b = 0.1, on (x, ẋ, θ, θ̇).
inline std::array<double, 4> Rhs(const std::array<double, 4>& y, double u) {
  const double M = 0.5, m = 0.5, l = 0.5, g = 9.82, b = 0.1;
  const double c = std::cos(y[2]), s = std::sin(y[2]), w2 = y[3] * y[3];
  const double xdd = (2 * m * l * w2 * s + 3 * m * g * s * c + 4 * u - 4 * b * y[1]) /
                     (4 * (M + m) - 3 * m * c * c);
  const double tdd = (-3 * m * l * w2 * s * c - 6 * (M + m) * g * s - 6 * (u - b * y[1]) * c) /
                     (4 * l * (M + m) - 3 * m * l * c * c);
  return {y[1], xdd, y[3], tdd};
}

// RK4 over dt in `substeps` steps, u held.
inline std::array<double, 4> Step(std::array<double, 4> y, double u, double dt, int substeps = 10) {
  const double h = dt / substeps;
  auto add = [](const std::array<double, 4>& a, const std::array<double, 4>& k, double f) {
    return std::array<double, 4>{a[0] + f * k[0], a[1] + f * k[1], a[2] + f * k[2],
                                 a[3] + f * k[3]};
  };
  for (int i = 0; i < substeps; ++i) {
    const auto k1 = Rhs(y, u), k2 = Rhs(add(y, k1, h / 2), u), k3 = Rhs(add(y, k2, h / 2), u),
               k4 = Rhs(add(y, k3, h), u);
    for (int j = 0; j < 4; ++j) y[j] += h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
  }
  return y;
}

inline json Observe(const std::array<double, 4>& y) {
  return {y[0], y[1], std::cos(y[2]), std::sin(y[2]), y[3]};
}

// Random states (θ uniform, |θ̇| ≤ 3, |ẋ| ≤ 2) and actions (|u| ≤ 10), each stepped once by
// the simulator over 0.05 s: a POST .../transitions body.
inline json RandomTransitions(int n, unsigned seed) {
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> th(-M_PI, M_PI), v(-2, 2), w(-3, 3), x(-1, 1), u(-10, 10);
  json out = json::array();
  for (int i = 0; i < n; ++i) {
    const std::array<double, 4> y{x(gen), v(gen), th(gen), w(gen)};
    const double a = u(gen);
    out.push_back({{"x", Observe(y)}, {"u", {a}}, {"x_next", Observe(Step(y, a, 0.05))}});
  }
  return {{"transitions", out}};
}

}  // namespace sindyrl_test::cartpole
