#pragma once
// The benchmarks' fixed problems: the pendulum and oscillator of docs/environments.md with the
// models a good fit gives, an NN model trained on pendulum data, and fit data sets of the
// issue's sizes. Everything is drawn from seeded Rngs, so a run is reproducible and the NumPy
// peers can be fed exactly the same numbers (WriteMatrix).

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "model/dynamics_model.hpp"
#include "optimizer/stlsq.hpp"
#include "planner/planner.hpp"
#include "replay/replay_buffer.hpp"

namespace sindyrl::bench {

struct PlanCase {
  std::string name;
  std::shared_ptr<const DynamicsModel> model;
  ControlProblem problem;
  Eigen::VectorXd x0;
  // Useful flops of one row-step: KernelFlops for a sparse model, 2·Σ in·out of its layers for
  // the NN.
  double flops_per_eval = 0.0;
};

// SINDy, degree-2 library over (cos_th, sin_th, thdot, u): 15 features, Ξ of the true
// dynamics; x0 hanging down, slightly off.
PlanCase PendulumCase();
// SINDy, degree-2 library over (p, v, u): 10 features, the steady phase (ω² = 2, γ = 0.3);
// cost tracks p_ref(t) = sin(2πt/10).
PlanCase OscillatorCase();
// An E-SINDy-like ensemble of the pendulum: `members` Ξs, each the true terms perturbed by 2 %
// plus spurious small terms (about 13 nonzeros each, seeded), the aggregate their mean. The
// single-model reference of the same sparsity is member 0 (EnsembleMemberCase).
PlanCase EnsemblePendulumCase(int members);
PlanCase EnsembleMemberCase(int members);
// The cart-pole (x, x_dot, cos_th, sin_th, thdot; u) as a mass-matrix model with its true
// constants: ẍ + 0.125 cos θ·θ̈ = u − 0.1 ẋ + 0.125 sin θ·θ̇², θ̈ + 3 cos θ·ẍ = −29.46 sin θ;
// x0 hanging down, slightly off; the swing-up's cost.
PlanCase CartpoleMassMatrixCase();
// Useful flops of one kernel row-step of a sparse model: its products, 2 per nonzero, its biases
// and the Euler step (2 per state); not the insides of sin/cos, atan2, √ or the cost.
double KernelFlops(const DynamicsModel& model);
// model.kind "nn" (default 4-64-64-3 network) trained briefly on pendulum transitions.
PlanCase PendulumNnCase();
// The oscillator's problem with a model.kind "nn" model (default 3-64-64-2) trained briefly on
// the steady phase's dynamics at random states and actions.
PlanCase OscillatorNnCase();

// Pendulum transitions under uniform random actions (RK4, 4 substeps; observation noise σ),
// episodes of 400 steps from θ ~ U(−π, π).
std::vector<Transition> PendulumTransitions(int n, double sigma, uint64_t seed);

struct FitCase {
  std::string name;
  Eigen::MatrixXd theta, y;
  StlsqOptions options;
};

// features 8: pendulum data, an explicit 8-term library; 15: pendulum data (σ = 0.01),
// degree 2 (nearly singular: cos² + sin² ≈ 1); 20: oscillator-like data (p, v, u uniform),
// degree 3, y = f + N(0, 0.01²).
FitCase MakeFitCase(int rows, int features);

// Raw little-endian float64, row-major, with a "ROWS COLS\n" text header file next to it
// (path + ".shape"), which NumPy reads with np.fromfile.
void WriteMatrix(const std::string& path, const Eigen::MatrixXd& m);

}  // namespace sindyrl::bench
