#pragma once
// What one session may ask of this daemon, checked once when a session is created (never when
// a stored one is read back: what was stored is served). Two kinds of bound:
// - what the daemon supports at all (sizes, and the work of one plan, fit or gradient step),
//   fixed here: a configuration past one is 400 invalid_argument naming the field;
// - the operator's limits (daemon flags): 429 resource_exhausted naming the field and the flag.

#include <cstdint>
#include <vector>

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

inline constexpr int64_t kMaxSubset = kMaxBufferCapacity;  // model.ensemble.n_subset

struct SessionLimits {
  int64_t max_buffer_capacity = 1000000;  // buffer.capacity, agent.buffer_capacity
  // The rollout row-steps one act costs (the planner kind's plan_budget,
  // planner/planner_kinds.hpp: planner.population × planner.horizon × planner.iterations for cem).
  int64_t max_plan_budget = 10000000;
  // What one act costs the rollout kernel (PlanCost): its time is about this × the kernel's
  // cost per unit (docs/operations.md, "Limits": under 2 s at the default on the measured machine).
  int64_t max_plan_cost = 15000000000;
  // Design-matrix values one fit builds (FitCells): its memory is about 8 bytes × 3 × this,
  // its time this × features × iterations.
  int64_t max_fit_cells = 50000000;
  int max_history = 100;  // history_limit: models kept per session
  // What one training of a dyna session's policy costs after a published model (TrainCost),
  // in the units of max_plan_cost: at the default, PPO's defaults for 200000 steps on a
  // 3-state pendulum (1.6·10^11) fit six times over.
  int64_t max_train_cost = 1000000000000;
};

// What one row-step of a rollout costs besides the model (drawing the actions, integrating,
// the cost terms), in the units of one feature × state: calibrated on the rollout kernel
// (docs/operations.md, "Limits"), where a small model's act is this overhead.
inline constexpr int64_t kPlanStepOverhead = 50;

// The rollout kernel's work for one act: population × horizon × iterations (cem) × copies
// (an ensemble's particles or members under planner.uncertainty) × stages (4 for rk4) × (the
// cost of one model step + kPlanStepOverhead), where a model step costs features × states for
// the sparse kinds (every coefficient nonzero at worst) and the network's parameters for nn.
// A double: the product may pass 2^63.
double PlanCost(const SessionConfig& config);

// The work of one training of agent.kind dyna's policy, in the units of PlanCost: steps_per_fit
// surrogate steps, each a model step as a plan's row-step costs it, plus the networks' work per
// step. A forward pass costs the network's parameters and a backward pass two of them, so for
// ppo (policy and value network) a rollout's forward plus epochs × (forward + backward); for
// gradient the policy's forward and backward plus the model's Jacobian (states + actions model
// steps) on the way back. 0 for the other agents.
double TrainCost(const SessionConfig& config);

// The design-matrix values one fit builds at worst, for the sparse kinds: the window
// (buffer.capacity rows at most) × features, plus each ensemble member's rows × features.
// `member_rows`: the rows each member is given (POST .../refit ensemble.rows); null: drawn.
double FitCells(const SessionConfig& config,
                const std::vector<std::vector<int64_t>>* member_rows = nullptr);

// Error(kInvalidArgument) naming the first field past what the daemon supports.
void CheckSupported(const SessionConfig& config);

// The planning budget of a configuration as counted against max_plan_budget.
int64_t PlanBudget(const SessionConfig& config);

// Error(kResourceExhausted) naming the first field past an operator's limit.
void CheckSessionLimits(const SessionConfig& config, const SessionLimits& limits);

// For POST .../refit with ensemble.rows: Error(kInvalidArgument) when there are more lists than
// members or a list is longer than buffer.capacity and n_subset, Error(kResourceExhausted) when
// the fit they ask for is over --max-fit-cells. Before any work.
void CheckRefitRows(const SessionConfig& config, const std::vector<std::vector<int64_t>>& rows,
                    const SessionLimits& limits);

}  // namespace sindyrl
