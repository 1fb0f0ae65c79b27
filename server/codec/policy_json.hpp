#pragma once
// GET /v1/sessions/{id}/policy: a dyna session's trained policy as the contract reports it.
// No HTTP here.

#include <nlohmann/json.hpp>

#include "policy/policy_snapshot.hpp"
#include "session/session_config.hpp"

namespace sindyrl {

// policy_version, model_version, trainer, architecture{hidden, activation, inputs, outputs},
// training{iterations, surrogate_steps, surrogate_return, seconds, history[...]} and sparse
// {feature_names, coefficients, equations, nonzero, surrogate_return} (null when the
// distillation is empty). With `weights`: weights{layers[{w, b}], log_std, obs_mean, obs_std,
// centre, half_range, value{layers} where the trainer has a value network}. A return that is
// not finite (a rollout that diverged) is null.
nlohmann::json PolicySnapshotToJson(const PolicySnapshot& policy, const SessionConfig& config,
                                    bool weights = false);

}  // namespace sindyrl
