#pragma once
// The benchmark environments, exactly as the project's benchmark definition fixes them
// (restated in docs/environments.md): the interface and registry (envs/environment.hpp) and the
// pieces of single environments that the tests and the other client parts read.

#include <Eigen/Dense>
#include <memory>

#include "envs/environment.hpp"

namespace sindyrl {

struct PendulumParams {
  double g = 9.81;
  double b = 0.1;
};

// Only the tests change it: b = 0 makes the energy a constant of the motion.
struct CartDoublePendulumParams {
  double b = 0.1;  // cart friction, N·s/m
};

// The two environments the tests build with other parameters.
std::unique_ptr<Environment> MakePendulum(const PendulumParams& params);
std::unique_ptr<Environment> MakeCartDoublePendulum(const CartDoublePendulumParams& params);

// The oscillator's parameter schedule (three phases, smoothstep s(x) = 3x² − 2x³).
double Smoothstep(double x);
double OscillatorOmega2(double t);
double OscillatorGamma(double t);
double OscillatorReference(double t);  // p_ref(t) = sin(2π·t/10)

// PILCO's cart-pole: (ẍ, θ̈) at (ẋ, cos θ, sin θ, θ̇) under the force u.
struct CartpoleAccel {
  double xddot = 0.0, thddot = 0.0;
};
CartpoleAccel CartpoleAcceleration(double xdot, double cos_th, double sin_th, double thdot,
                                   double u);

// PILCO's cart-double-pendulum: (ẍ, θ̈₁, θ̈₂) solving M(q)·q̈ = r at (ẋ, cos θ₁, sin θ₁, cos θ₂,
// sin θ₂, θ̇₁, θ̇₂) under the force u with cart friction b. The simulator (at cos, sin of its
// angles) and the oracle's model (at the observed pairs) both call it.
struct CartDoublePendulumAccel {
  double xddot = 0.0, th1ddot = 0.0, th2ddot = 0.0;
};
CartDoublePendulumAccel CartDoublePendulumAcceleration(double xdot, double c1, double s1, double c2,
                                                       double s2, double th1dot, double th2dot,
                                                       double u, double b);
// PILCO's saturating cost of a true state: 1 − exp(−d²/(2·0.5²)), d the outer tip's distance
// from the upright tip (0, 1.2).
double CartDoublePendulumPilcoCost(const Eigen::VectorXd& x);

// Gymnasium's angle_normalize: ((a + π) mod 2π) − π with Python's floor modulo.
double GymNormalize(double a);

}  // namespace sindyrl
