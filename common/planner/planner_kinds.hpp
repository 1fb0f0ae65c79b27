#pragma once
// One row per planner kind: everything the layers that handle kinds need to know about one
// (its name, its own options' JSON fields, what a plan costs, how to build it). The codec's
// allowed fields and "must be one of" texts, the daemon's budget, the client's help and the
// paper's schedule loop over this table; a new kind is a row here, its file beside this one,
// its options in PlannerOptions and their JSON in codec/planner_codec.cpp.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/names.hpp"
#include "planner/planner.hpp"

namespace sindyrl {

struct PlannerKindRow {
  PlannerOptions::Kind kind;
  const char* name;  // PlannerKindName(kind)
  // The planner.* fields of this kind's own options (beside kPlannerCommonFields).
  std::vector<const char*> fields;
  // Draws a population of candidate sequences (planner/candidates.hpp): random shooting, CEM.
  bool sampling = false;
  // Appended to "planner.x is not a known field" when x is another kind's field.
  std::string refused_hint;
  // The kind's own options, after the common fields and before the uncertainty's (ids as
  // PlannerOptions::Validate's); nothing when they are right.
  Issue (*validate)(const PlannerOptions& options);
  std::unique_ptr<Planner> (*make)(const PlannerOptions& options);  // options already valid
  // The daemon's plan budget: rollout row-steps of one plan on nx states and nu actions.
  int64_t (*plan_budget)(const PlannerOptions& options, int nx, int nu);
  const char* budget_terms;  // what plan_budget multiplies, in the contract's fields
  const char* cost_terms;    // the part of the plan cost's message that is the kind's
  // A paper row's planner, "cem 300 × 30 × 10 it." (without the integrator).
  std::string (*describe)(const PlannerOptions& options);
};

// The planner.* fields every kind accepts.
inline constexpr const char* kPlannerCommonFields[] = {"kind", "horizon",    "population",
                                                       "seed", "integrator", "uncertainty"};

// In enum order.
const std::vector<PlannerKindRow>& PlannerKinds();
const PlannerKindRow& PlannerKindOf(PlannerOptions::Kind kind);
std::optional<PlannerOptions::Kind> ParsePlannerKind(std::string_view name);
// "random_shooting, cem or ilqr" (`last` between the last two).
std::string PlannerKindList(const char* last = " or ");
// The kinds whose row says `sampling`, in table order.
std::vector<PlannerOptions::Kind> SamplingPlannerKinds();

}  // namespace sindyrl
