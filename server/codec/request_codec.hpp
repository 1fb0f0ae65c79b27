#pragma once
// JSON ⇄ core types of the per-session requests of the v1 contract (transitions, refit, act,
// predict, step) and of their answers. Every reader validates the whole body before returning
// (types, shapes, finiteness, unknown fields) and throws Error(kInvalidArgument) naming the
// field by its JSON path. No HTTP here.

#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "control/linearize.hpp"
#include "control/lqr.hpp"
#include "session/session.hpp"

namespace sindyrl {

// POST .../transitions: {"transitions": [{x, u, x_next, t?}, ...]}.
struct TransitionsRequest {
  std::vector<Transition> batch;
  std::vector<bool> has_t;
};
TransitionsRequest ParseTransitionsRequest(const nlohmann::json& body, const SessionConfig& config);
nlohmann::json PushResultToJson(const PushResult& result);

// POST .../refit: {} or {"window": n}, and for an ensemble optionally
// {"ensemble": {"rows": [[i, ...], ...], "features": [[j, ...], ...]}} (each member's rows of
// the fit window, oldest 0, and kept features; either may be left out).
struct RefitRequest {
  std::optional<int64_t> window;
  std::optional<EnsembleDraws> draws;
};
RefitRequest ParseRefitRequest(const nlohmann::json& body);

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

// POST .../linearize: {"x", "u", "t"?, "members"?}. members only on an ensemble.
struct LinearizeRequest {
  Eigen::VectorXd x, u;
  double t = 0.0;
  bool members = false;
};
LinearizeRequest ParseLinearizeRequest(const nlohmann::json& body, const SessionConfig& config);
// {"A", "B", "A_d", "B_d"}: the model's Jacobian (a, b) and the step's.
nlohmann::json LinearizationToJson(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                                   const StepLinearization& step);

// POST .../lqr: {"x", "u", "t"?, "Q"?, "R"?}; Q state_dim × state_dim symmetric positive
// semidefinite, R action_dim × action_dim symmetric positive definite.
struct LqrRequest {
  Eigen::VectorXd x, u;
  double t = 0.0;
  std::optional<Eigen::MatrixXd> q, r;
};
LqrRequest ParseLqrRequest(const nlohmann::json& body, const SessionConfig& config);
// {"K", "P", "Q", "R", "closed_loop_eigenvalues": [[re, im], ...], "spectral_radius"}.
nlohmann::json LqrResultToJson(const LqrResult& result, const Eigen::MatrixXd& q,
                               const Eigen::MatrixXd& r);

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

// GET .../transitions: the page's transitions and counters.
nlohmann::json TransitionPageToJson(const TransitionPage& page);

}  // namespace sindyrl
