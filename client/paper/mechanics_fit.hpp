#pragma once
// The report's model-quality experiment for the mechanical systems (the cart-pole and the
// cart-double-pendulum): a model fitted through the API on random transitions, then judged on
// held-out data the fit never saw: the acceleration R² of each velocity, and the angle error of
// open-loop rollouts after 1 s and 2 s. Run for the explicit form and for the mass-matrix form on
// the same data, so the two compare directly.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace sindyrl {

struct MechanicsFitOptions {
  std::string env;          // "cartpole" or "cart-double-pendulum"
  std::string form;         // "explicit" or "mass_matrix"
  int transitions = 400;    // random-action transitions from the fit distribution
  double sigma = 0.0;       // observation noise on x and x_next
  int explicit_degree = 3;  // the explicit form's polynomial degree
  double threshold = 0.05;  // STLSQ threshold
  uint64_t seed = 0;
};

struct MechanicsFit {
  MechanicsFitOptions options;
  nlohmann::json model;         // GET .../model after the fit
  std::vector<double> r2;       // per velocity, held-out acceleration
  double angle_error_1s = 0.0;  // median over rollouts of the largest |wrap(Δθ)|
  double angle_error_2s = 0.0;
  double fit_seconds = 0.0;  // the refit request's wall time
  int64_t nonzero = 0;       // the right-hand side's nonzero coefficients
  std::string error;         // why it did not finish ("" when it did)
};

// Never throws; a failure is in `error`.
MechanicsFit RunMechanicsFit(const std::string& server, const MechanicsFitOptions& options);
nlohmann::json MechanicsFitJson(const MechanicsFit& r);

}  // namespace sindyrl
