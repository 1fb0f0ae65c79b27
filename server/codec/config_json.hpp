#pragma once
// JSON ⇄ core types for the v1 API. Every parser validates the whole value before returning
// (types, ranges, shapes, finiteness, unknown fields) and throws Error(kInvalidArgument) with
// one sentence naming the offending field by its JSON path ("model.optimizer.treshold is not a
// known field"). Writers emit only finite numbers (null where a value is not finite).
// No HTTP here: http_server.cpp maps the errors to statuses.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "limits/limits.hpp"
#include "session/session.hpp"

namespace sindyrl {

// Limits the parser enforces beyond the core's own Validate(), so that one request cannot ask
// for memory or CPU the daemon cannot give.
inline constexpr int kMaxVariables = 64;                  // state and action components each
inline constexpr int kMaxFeatures = 1000;                 // library size
inline constexpr int64_t kMaxBufferCapacity = 10000000;   // transitions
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

// A full session configuration. Required: state_names, action_names, dt, action_bounds, cost.
SessionConfig ParseSessionConfig(const nlohmann::json& body);
// The same, then the operator's limits (limits.hpp): a valid configuration past one is
// Error(kResourceExhausted). For new sessions; a stored one is restored without them.
SessionConfig ParseSessionConfig(const nlohmann::json& body, const SessionLimits& limits);
// The full configuration with every default filled in; ParseSessionConfig(SessionConfigToJson(c))
// gives back c.
nlohmann::json SessionConfigToJson(const SessionConfig& config);

// ISO 8601 UTC with milliseconds, e.g. "2024-05-01T12:34:56.789Z".
std::string FormatTimestamp(double seconds_since_epoch);

// The session object of the contract: id, the configuration, buffer_size, model_version,
// created_at.
nlohmann::json SessionToJson(const Session& session);
// The list entry: id, name, kind (model.kind), agent (agent.kind), buffer_size, model_version,
// created_at.
nlohmann::json SessionSummaryToJson(const Session& session);

// version, kind, state_names, action_names, features, coefficients, equations, fit{...}.
// sindy, ls: fit{samples, at_transition, rmse, nonzero, seconds, iterations}. nn: features,
// coefficients and equations are null (a network has no Ξ), a "note" says so, "network"
// describes it and fit{samples, at_transition, rmse, seconds, steps, total_steps, fit_index,
// initial_loss, loss}.
nlohmann::json ModelSnapshotToJson(const ModelSnapshot& snapshot, const SessionConfig& config);
// GET .../model of a dqn session: kind "dqn", no Ξ (null, with a note), and "agent": the
// Q-network and its training state.
nlohmann::json DqnReportToJson(const SessionConfig& config, const DqnStats& stats);

// POST .../transitions: {"transitions": [{x, u, x_next, t?}, ...]}.
struct TransitionsRequest {
  std::vector<Transition> batch;
  std::vector<bool> has_t;
};
TransitionsRequest ParseTransitionsRequest(const nlohmann::json& body, const SessionConfig& config);
nlohmann::json PushResultToJson(const PushResult& result);

// POST .../refit: {} or {"window": n}.
std::optional<int64_t> ParseRefitRequest(const nlohmann::json& body);

// POST .../act: {"x", "t"?, "return_plan"?, "explore"?, "greedy"?}; t defaults to 0.
// greedy is for a dqn agent (accepted and ignored by mbrl); explore is refused for dqn.
struct ActRequest {
  Eigen::VectorXd x;
  double t = 0.0;
  ActOptions options;
};
ActRequest ParseActRequest(const nlohmann::json& body, const SessionConfig& config);
nlohmann::json ActResultToJson(const ActResult& result);

// POST .../predict: {"x", "u": [[...], ...], "t"?}.
struct PredictRequest {
  Eigen::VectorXd x;
  Eigen::MatrixXd u;  // steps × action_dim
  double t = 0.0;
};
PredictRequest ParsePredictRequest(const nlohmann::json& body, const SessionConfig& config);
nlohmann::json StatesToJson(const Eigen::MatrixXd& states);

// POST .../step: {"transition": {x, u, x_next, t?}, "t"?, "return_plan"?, "explore"?,
// "greedy"?}. t defaults to transition.t + dt; without either it is refused.
struct StepRequest {
  TransitionsRequest transition;  // exactly one
  double t = 0.0;
  ActOptions options;
};
StepRequest ParseStepRequest(const nlohmann::json& body, const SessionConfig& config);
// The step answer: the push result's fields and the act result's, in one object.
nlohmann::json StepResultToJson(const PushResult& push, const ActResult& act);

// A number for a response: the value when finite, else null.
nlohmann::json FiniteOrNull(double value);

}  // namespace sindyrl
