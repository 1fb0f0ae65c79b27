#pragma once
// Cross-entropy method: Gaussian sequences around a mean warm-started from the previous plan
// (shifted one step), refit to the elites each iteration. Sample 0 is the mean itself, so a
// good warm start is never lost to sampling noise.

#include <memory>

#include "planner/planner.hpp"

namespace sindyrl {

// options.kind must be kCem; options.Validate() must pass.
std::unique_ptr<Planner> MakeCemPlanner(const PlannerOptions& options);

}  // namespace sindyrl
