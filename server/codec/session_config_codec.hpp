#pragma once
// JSON ⇄ SessionConfig, the session-configuration part of the v1 contract. The reader checks
// types, shapes, names and unknown fields itself and leaves ranges to the core's
// SessionConfig::Validate, whose field ids it turns into the request's JSON paths. No HTTP here.

#include <nlohmann/json.hpp>

#include "session/session_config.hpp"

namespace sindyrl {

// Where a configuration comes from. A request is held to what this daemon supports
// (limits/budget.hpp: CheckSupported); a configuration the daemon stored itself is read back
// without those bounds, so tightening one never makes a daemon refuse its own data directory.
enum class ConfigSource { kRequest, kStored };

// A full session configuration. Required: state_names, action_names, dt, action_bounds, cost.
// Error(kInvalidArgument) naming the offending field by its JSON path.
SessionConfig ParseSessionConfig(const nlohmann::json& body, ConfigSource source);
// The full configuration with every default filled in; ParseSessionConfig(SessionConfigToJson(c))
// gives back c.
nlohmann::json SessionConfigToJson(const SessionConfig& config);

}  // namespace sindyrl
