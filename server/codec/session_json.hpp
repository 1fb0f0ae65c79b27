#pragma once
// The answers that describe a session and its model: the session object, its list entry, and
// the model report of GET .../model (per learner kind: codec/kind_codecs.hpp). No HTTP here.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "session/session.hpp"

namespace sindyrl {

// ISO 8601 UTC with milliseconds, e.g. "2024-05-01T12:34:56.789Z".
std::string FormatTimestamp(double seconds_since_epoch);

// The session object of the contract: id, the configuration, buffer_size, model_version,
// created_at.
nlohmann::json SessionToJson(const Session& session);
// The list entry: id, name, kind (model.kind), agent (agent.kind), buffer_size, model_version,
// created_at, last_refit_at (null: no fit published since the daemon started), act_latency
// (seconds: count, last, recent_mean and recent_max of the latest SessionActivity::kRecentActs).
nlohmann::json SessionSummaryToJson(const Session& session);

// version, kind, state_names, action_names, features, coefficients, equations, fit{...}, as
// the snapshot's kind reports them; an ensemble's members when `members`.
nlohmann::json ModelSnapshotToJson(const ModelSnapshot& snapshot, const SessionConfig& config,
                                   bool members = false);
// GET .../model of a session whose learner has no dynamics model (dqn): what it reports of
// itself instead. Nothing for the model learners.
std::optional<nlohmann::json> LearnerReportToJson(const Session& session);

}  // namespace sindyrl
