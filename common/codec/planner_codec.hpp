#pragma once
// The planner object of a session's configuration, read and written in one place: the daemon
// reads a request's and writes the session object's, the client writes its request bodies'.
// The fields each kind accepts come from the kind table (planner/planner_kinds.hpp); the wire
// format is the contract's (api/openapi.yaml: planner.iterations etc., flat).

#include <nlohmann/json.hpp>

#include "codec/json_read.hpp"
#include "planner/planner.hpp"

namespace sindyrl::codec {

// Reads `planner` over *options (planner.kind first: it decides which fields are allowed).
// Types and shapes are checked here, ranges by options->Validate(); throws
// Error(kInvalidArgument) naming the field ("planner.horizon must be an integer, ...").
void ReadPlanner(const json& planner, PlannerOptions* options);

struct PlannerJsonStyle {
  // Every field (the session object); false: integrator and ilqr.warm_start only where they
  // are not the contract's defaults (the bodies the client writes).
  bool defaults = true;
  bool uncertainty = false;  // planner.uncertainty (the daemon's, for an ensemble model)
};
json PlannerToJson(const PlannerOptions& options, const PlannerJsonStyle& style = {});

}  // namespace sindyrl::codec
