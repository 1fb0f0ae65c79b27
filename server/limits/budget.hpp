#pragma once
// What one session may ask of this daemon, checked once when a session is created (never when
// a stored one is read back: what was stored is served). Two kinds of bound:
// - what the daemon supports at all (sizes, and the work of one plan, fit or gradient step),
//   fixed here: a configuration past one is 400 invalid_argument naming the field;
// - the operator's limits (daemon flags): 429 resource_exhausted naming the field and the flag.

#include <cstdint>

#include "session/session_config.hpp"

namespace sindyrl {

inline constexpr int kMaxVariables = 64;   // state and action components each
inline constexpr int kMaxFeatures = 1000;  // library size
inline constexpr int kMaxCostTerms = 256;
inline constexpr int64_t kMaxBufferCapacity = 10000000;  // transitions
inline constexpr int64_t kMaxRefitEvery = 1000000000;
inline constexpr int64_t kMaxPlanWork = 10000000;         // planner.population × planner.horizon
inline constexpr int64_t kMaxPlanFeatureWork = 20000000;  // planner.population × features
inline constexpr int kMaxHistoryLimit = 1000;
inline constexpr int64_t kMaxPredictSteps = 100000;
// Networks (model.kind nn, agent.kind dqn).
inline constexpr int64_t kMaxNetworkParameters = 1000000;   // weights and biases of one network
inline constexpr int64_t kMaxHistoryParameters = 20000000;  // nn parameters × history_limit
inline constexpr int64_t kMaxNnFitWork = 20000000000;       // steps × batch_size × parameters
inline constexpr int64_t kMaxPlanNnWork = 10000000000;      // population × horizon × parameters
inline constexpr int64_t kMaxDqnStepWork = 100000000;       // agent.batch_size × parameters
inline constexpr int64_t kMaxDqnReplayValues = 20000000;    // agent.buffer_capacity × observation
// Lists longer than this are refused before they are read (a cheap guard; the checks below
// give the exact bound).
inline constexpr size_t kMaxListLength = 1000;

struct SessionLimits {
  int64_t max_buffer_capacity = 1000000;  // buffer.capacity, agent.buffer_capacity
  // planner.population × planner.horizon × planner.iterations (1 for random_shooting): the
  // rollouts one act costs.
  int64_t max_plan_budget = 10000000;
  int max_history = 100;  // history_limit: models kept per session
};

// Error(kInvalidArgument) naming the first field past what the daemon supports.
void CheckSupported(const SessionConfig& config);

// The planning budget of a configuration as counted against max_plan_budget.
int64_t PlanBudget(const SessionConfig& config);

// Error(kResourceExhausted) naming the first field past an operator's limit.
void CheckSessionLimits(const SessionConfig& config, const SessionLimits& limits);

}  // namespace sindyrl
