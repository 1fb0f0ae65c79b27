#pragma once
// A trained policy as a session publishes it: immutable, shared by act, GET .../policy and the
// store, as a ModelSnapshot is.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "nn/mlp.hpp"
#include "planner/planner.hpp"
#include "policy/policy.hpp"
#include "policy/sparse_policy.hpp"

namespace sindyrl {

// One training after a published model.
struct PolicyTraining {
  int64_t policy_version = 0;
  int64_t model_version = 0;
  double surrogate_return = 0;  // the trainer's measure (TrainResult), −∞ allowed
  double seconds = 0;
  int64_t surrogate_steps = 0;
};

struct PolicySnapshot {
  int64_t version = 0;        // 1 for the first trained policy
  int64_t model_version = 0;  // the model it was last trained in
  std::string trainer;        // "ppo", "gradient"
  Policy policy;              // the network: mean, log-std, observation filter
  std::optional<Mlp> value;   // ppo's value network (reads the policy's filter)
  // value's output × value_scale is the value in the reward's units (PPO's reward scaling
  // divides by the return's std); NaN when unknown (a policy stored before it was kept), and
  // then the value is not used as a terminal cost.
  double value_scale = 1.0;
  SparsePolicy sparse;       // empty when the distillation failed
  double sparse_error = 0;   // its held-out RMS error against the network's actions
  double sparse_return = 0;  // the sparse policy's surrogate return
  double policy_return = 0;  // the network's mean-action return on the same starts
  // Totals over every training, and each training (oldest first, at most kHistory).
  int64_t iterations = 0;
  int64_t surrogate_steps = 0;
  double seconds = 0;
  std::vector<PolicyTraining> history;
  static constexpr size_t kHistory = 1000;
};

using PolicyPtr = std::shared_ptr<const PolicySnapshot>;

// act "guided"'s terminal cost: −value_scale·V(filtered x), the value of the policy that
// trained in the model; null without a usable value network.
TerminalCostPtr ValueTerminalCost(const PolicyPtr& policy);

}  // namespace sindyrl
