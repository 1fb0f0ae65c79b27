#pragma once
// Limits an operator sets with daemon flags on what one session may ask for. A configuration
// past one is valid but refused here with 429 resource_exhausted naming the field and the flag;
// values past what the daemon supports at all stay 400 invalid_argument (config_json.hpp).

#include <cstdint>

#include "session/session.hpp"

namespace sindyrl {

struct SessionLimits {
  int64_t max_buffer_capacity = 1000000;  // buffer.capacity, agent.buffer_capacity
  // planner.population × planner.horizon × planner.iterations (1 for random_shooting): the
  // rollouts one act costs.
  int64_t max_plan_budget = 10000000;
  int max_history = 100;  // history_limit: models kept per session
};

// The planning budget of a configuration as counted against max_plan_budget.
int64_t PlanBudget(const SessionConfig& config);

// Error(kResourceExhausted) naming the first field past a limit; nothing when within them.
void CheckSessionLimits(const SessionConfig& config, const SessionLimits& limits);

}  // namespace sindyrl
