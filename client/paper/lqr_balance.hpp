#pragma once
// The report's LQR balance: a cart-pole model fitted by SINDy near the upright, its discrete LQR
// gain from the daemon (POST .../lqr at the upright), and that gain alone holding the true
// cart-pole from a tilt of 0.2 rad. Everything goes through the API: the client pushes the
// transitions, refits, asks for the gain, and closes the loop on its own simulator.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace sindyrl {

// The fit's data: transitions from states drawn uniformly near the upright (|x| ≤ 0.5,
// |ẋ| ≤ 0.5, |θ − π| ≤ 0.3, |θ̇| ≤ 1) under uniform random forces, each one step of the true
// cart-pole; the library is explicit polynomial degree 3 (the derivatives issue's setting).
inline constexpr int kLqrBalanceTransitions = 600;
inline constexpr int kLqrBalanceDegree = 3;
inline constexpr double kLqrBalanceTilt = 0.2;  // |θ₀ − π|, the sign alternating with the seed

struct LqrBalance {
  uint64_t seed = 0;
  bool success = false;      // the cart-pole's success rule over its 400 steps
  double max_error = 0.0;    // max |wrap(θ − π)| over the last 100 steps
  double max_force = 0.0;    // max |u| applied
  std::vector<double> gain;  // K, 1 × 5 over [x, ẋ, cos θ, sin θ, θ̇]
  double spectral_radius = 0.0;
  int64_t model_version = 0;
  std::string error;  // why the run did not finish ("" when it did)
};

// One seed: its own data, session, gain and start. Never throws; a failure is in `error`.
LqrBalance RunLqrBalance(const std::string& server, uint64_t seed);

nlohmann::json LqrBalanceJson(const LqrBalance& r);

}  // namespace sindyrl
