#pragma once
// The report's planner: i.i.d. uniform sequences within bounds, first action of the cheapest.

#include <memory>

#include "planner/planner.hpp"

namespace sindyrl {

// options.kind must be kRandomShooting; options.Validate() must pass.
std::unique_ptr<Planner> MakeRandomShootingPlanner(const PlannerOptions& options);

}  // namespace sindyrl
