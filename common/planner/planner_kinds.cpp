#include "planner/planner_kinds.hpp"

#include <cassert>

#include "core/error.hpp"
#include "planner/cem.hpp"
#include "planner/ilqr.hpp"
#include "planner/random_shooting.hpp"

namespace sindyrl {

const char* PlannerKindName(PlannerOptions::Kind kind) {
  switch (kind) {
    case PlannerOptions::Kind::kRandomShooting:
      return "random_shooting";
    case PlannerOptions::Kind::kCem:
      return "cem";
    case PlannerOptions::Kind::kIlqr:
      return "ilqr";
  }
  return "random_shooting";
}

namespace {

// Sampling planners: population × horizon rows per pass over the candidates.
int64_t SampledRows(const PlannerOptions& p, int passes) {
  return static_cast<int64_t>(p.population) * p.horizon * passes;
}

std::string SampledSize(const PlannerOptions& p) {
  return std::to_string(p.population) + " × " + std::to_string(p.horizon);
}

PlannerKindRow RandomShootingRow() {
  PlannerKindRow r;
  r.kind = PlannerOptions::Kind::kRandomShooting;
  r.sampling = true;
  r.validate = [](const PlannerOptions&) -> Issue { return std::nullopt; };
  r.make = MakeRandomShootingPlanner;
  r.plan_budget = [](const PlannerOptions& p, int, int) { return SampledRows(p, 1); };
  r.budget_terms = "planner.population × planner.horizon";
  r.cost_terms = "planner.population × planner.horizon";
  r.describe = SampledSize;
  return r;
}

PlannerKindRow CemRow() {
  PlannerKindRow r;
  r.kind = PlannerOptions::Kind::kCem;
  r.sampling = true;
  r.fields = {"iterations", "elites", "alpha", "init_std", "min_std"};
  r.validate = [](const PlannerOptions& p) { return p.cem.Validate(p.population); };
  r.make = MakeCemPlanner;
  r.plan_budget = [](const PlannerOptions& p, int, int) {
    return SampledRows(p, p.cem.iterations);
  };
  r.budget_terms = "planner.population × planner.horizon × planner.iterations";
  r.cost_terms = "planner.population × planner.horizon × planner.iterations";
  r.describe = [](const PlannerOptions& p) {
    return SampledSize(p) + " × " + std::to_string(p.cem.iterations) + " it.";
  };
  return r;
}

PlannerKindRow IlqrRow() {
  PlannerKindRow r;
  r.kind = PlannerOptions::Kind::kIlqr;
  r.fields = {"ilqr"};
  r.refused_hint = " for planner.kind ilqr (its options are under planner.ilqr)";
  r.validate = [](const PlannerOptions& p) -> Issue {
    if (Issue i = p.ilqr.Validate()) return i->Under("ilqr");
    // The backward pass needs one differentiable model: particles or members' statistics have
    // no Jacobian to follow.
    if (p.uncertainty != Uncertainty::kAggregate) {
      return FieldIssue{"uncertainty.mode", std::string("is ") + UncertaintyName(p.uncertainty) +
                                                "; the ilqr planner supports only aggregate"};
    }
    return std::nullopt;
  };
  r.make = MakeIlqrPlanner;
  // In row-steps of a rollout: per iteration the line search rolls line_search_steps closed
  // loops and scores them again as the planners do (2 row-steps each per step), and the
  // linearization takes one Jacobian of nx × (nx + nu) per step, costed as nx + nu
  // evaluations; the nominal is rolled and scored (and, with warm_start policy, rolled once
  // more as the previous policy); sampling's first plan adds a random shooting.
  r.plan_budget = [](const PlannerOptions& p, int nx, int nu) {
    const int64_t h = p.horizon;
    const int64_t per_iteration =
        h * (2 * static_cast<int64_t>(p.ilqr.line_search_steps) + nx + nu);
    const int64_t sampling =
        p.ilqr.init == IlqrOptions::Init::kSampling ? static_cast<int64_t>(p.population) * h : 0;
    const int64_t nominal = p.ilqr.warm_start == IlqrOptions::WarmStart::kPolicy ? 3 * h : 2 * h;
    return p.ilqr.iterations * per_iteration + nominal + sampling;
  };
  r.budget_terms = "the ilqr planner's work per act (planner.horizon × planner.ilqr)";
  r.cost_terms = "planner.population × planner.horizon";
  r.describe = [](const PlannerOptions& p) {
    std::string out =
        std::to_string(p.horizon) + " × " + std::to_string(p.ilqr.iterations) + " it.";
    if (p.ilqr.warm_start == IlqrOptions::WarmStart::kPolicy) out += ", policy start";
    return out;
  };
  return r;
}

// One builder per kind, by kind: the switch has no default, so a new kind without a row does
// not compile cleanly (-Wswitch).
PlannerKindRow RowFor(PlannerOptions::Kind kind) {
  switch (kind) {
    case PlannerOptions::Kind::kRandomShooting:
      return RandomShootingRow();
    case PlannerOptions::Kind::kCem:
      return CemRow();
    case PlannerOptions::Kind::kIlqr:
      return IlqrRow();
  }
  return RandomShootingRow();
}

std::vector<PlannerKindRow> BuildRows() {
  std::vector<PlannerKindRow> rows;
  for (auto k : {PlannerOptions::Kind::kRandomShooting, PlannerOptions::Kind::kCem,
                 PlannerOptions::Kind::kIlqr}) {
    rows.push_back(RowFor(k));
    rows.back().name = PlannerKindName(k);
  }
  // A kind with no options of its own refuses the others' fields naming the kinds that take
  // them (" for planner.kind random_shooting (only cem or ilqr takes it)").
  std::vector<std::string> with_options;
  for (const PlannerKindRow& r : rows) {
    if (!r.fields.empty()) with_options.emplace_back(r.name);
  }
  for (PlannerKindRow& r : rows) {
    if (r.fields.empty()) {
      r.refused_hint = std::string(" for planner.kind ") + r.name + " (only " +
                       JoinNames(with_options) + " takes it)";
    }
  }
  return rows;
}

}  // namespace

const std::vector<PlannerKindRow>& PlannerKinds() {
  static const std::vector<PlannerKindRow> rows = BuildRows();
  return rows;
}

const PlannerKindRow& PlannerKindOf(PlannerOptions::Kind kind) {
  const PlannerKindRow& r = PlannerKinds()[static_cast<size_t>(kind)];
  assert(r.kind == kind);
  return r;
}

std::optional<PlannerOptions::Kind> ParsePlannerKind(std::string_view name) {
  for (const PlannerKindRow& r : PlannerKinds()) {
    if (name == r.name) return r.kind;
  }
  return std::nullopt;
}

std::string PlannerKindList(const char* last) {
  std::vector<std::string> names;
  for (const PlannerKindRow& r : PlannerKinds()) names.emplace_back(r.name);
  return JoinNames(names, last);
}

std::vector<PlannerOptions::Kind> SamplingPlannerKinds() {
  std::vector<PlannerOptions::Kind> kinds;
  for (const PlannerKindRow& r : PlannerKinds()) {
    if (r.sampling) kinds.push_back(r.kind);
  }
  return kinds;
}

std::unique_ptr<Planner> MakePlanner(const PlannerOptions& options) {
  if (const Issue issue = options.Validate()) throw FieldError(*issue);
  return PlannerKindOf(options.kind).make(options);
}

}  // namespace sindyrl
