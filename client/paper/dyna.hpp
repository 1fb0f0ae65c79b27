#pragma once
// The report's "Policies learned in the model": agent.kind dyna (a policy trained in the SINDy
// model after each refit) beside the planners on Pendulum-v1, the cart-pole and the drifting
// oscillator, with each run's training cost (GET .../policy) and the sparse policy's equations.

#include <ostream>
#include <string>
#include <vector>

#include "paper/schedule.hpp"

namespace sindyrl {

void WriteDynaPolicies(const std::vector<Job>& jobs, std::ostream& md);
// The summary's line ("" when none of its rows ran).
std::string DynaHeadline(const std::vector<Job>& jobs);

}  // namespace sindyrl
