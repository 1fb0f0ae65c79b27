#pragma once
// The report's "Gradient-based planning": iLQR beside the sampling planners on the pendulum,
// Pendulum-v1, the cart-pole and the cart-double-pendulum, the oracle beside each, the LQR
// balance of the cart-pole from its SINDy model, and the wall time per environment step.

#include <ostream>
#include <string>
#include <vector>

#include "paper/lqr_balance.hpp"
#include "paper/schedule.hpp"

namespace sindyrl {

// The targets the report checks.
inline constexpr double kPendulumV1Best = -132.0;  // dynamic programming, random starts
inline constexpr int64_t kCartpoleIlqrSteps = 200;

// Whether the jobs hold a row of the section (then the paper also runs the LQR balance).
bool HasGradientRows(const std::vector<Job>& jobs);
void WriteGradientPlanning(const std::vector<Job>& jobs, const std::vector<LqrBalance>& lqr,
                           std::ostream& md);
// The summary's line ("" when none of its rows ran).
std::string GradientHeadline(const std::vector<Job>& jobs, const std::vector<LqrBalance>& lqr);

}  // namespace sindyrl
