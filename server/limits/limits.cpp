#include "limits/limits.hpp"

#include <string>

#include "core/error.hpp"

namespace sindyrl {
namespace {

[[noreturn]] void Exhausted(const std::string& what, int64_t value, int64_t limit,
                            const char* flag) {
  throw Error(ErrorCode::kResourceExhausted, what + " is " + std::to_string(value) +
                                                 "; this daemon allows at most " +
                                                 std::to_string(limit) + " (" + flag + ")");
}

}  // namespace

int64_t PlanBudget(const SessionConfig& c) {
  const bool cem = c.planner.kind == PlannerOptions::Kind::kCem;
  return static_cast<int64_t>(c.planner.population) * c.planner.horizon *
         (cem ? c.planner.iterations : 1);
}

void CheckSessionLimits(const SessionConfig& c, const SessionLimits& limits) {
  if (c.buffer_capacity > limits.max_buffer_capacity) {
    Exhausted("buffer.capacity", c.buffer_capacity, limits.max_buffer_capacity,
              "--max-buffer-capacity");
  }
  if (c.agent.dqn_agent() && c.agent.dqn.buffer_capacity > limits.max_buffer_capacity) {
    Exhausted("agent.buffer_capacity", c.agent.dqn.buffer_capacity, limits.max_buffer_capacity,
              "--max-buffer-capacity");
  }
  const int64_t budget = PlanBudget(c);
  if (budget > limits.max_plan_budget) {
    const bool cem = c.planner.kind == PlannerOptions::Kind::kCem;
    Exhausted(cem ? "planner.population × planner.horizon × planner.iterations"
                  : "planner.population × planner.horizon",
              budget, limits.max_plan_budget, "--max-plan-budget");
  }
  if (c.history_limit > limits.max_history) {
    Exhausted("history_limit", c.history_limit, limits.max_history, "--max-history");
  }
}

}  // namespace sindyrl
