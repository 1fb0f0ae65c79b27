// The kind tables (planner/planner_kinds.hpp, model/model_kind.hpp, session/session_config.hpp):
// every row's name round trips, every planner's factory builds it, its budget is positive, and
// the lists the messages quote name every kind.

#include <catch2/catch.hpp>
#include <set>
#include <string>

#include "mechanics/mechanics.hpp"
#include "model/model_kind.hpp"
#include "planner/planner_kinds.hpp"
#include "session/session_config.hpp"

namespace sindyrl {
namespace {

TEST_CASE("planner kinds: one row per kind, in enum order, each name its own", "[kinds]") {
  std::set<std::string> names;
  for (size_t i = 0; i < PlannerKinds().size(); ++i) {
    const PlannerKindRow& row = PlannerKinds()[i];
    CAPTURE(row.name);
    CHECK(static_cast<size_t>(row.kind) == i);
    CHECK(std::string(row.name) == PlannerKindName(row.kind));
    CHECK(ParsePlannerKind(row.name) == row.kind);
    CHECK(&PlannerKindOf(row.kind) == &row);
    CHECK(PlannerKindList().find(row.name) != std::string::npos);
    CHECK(names.insert(row.name).second);
    for (const char* f : row.fields) {
      for (const char* common : kPlannerCommonFields) CHECK(std::string(f) != common);
    }
  }
  CHECK_FALSE(ParsePlannerKind("no_such_planner"));
  CHECK(PlannerKindList() == "random_shooting, cem or ilqr");
}

TEST_CASE("planner kinds: every factory builds its kind, every budget is positive", "[kinds]") {
  for (const PlannerKindRow& row : PlannerKinds()) {
    CAPTURE(row.name);
    PlannerOptions o;
    o.kind = row.kind;
    REQUIRE_FALSE(o.Validate());
    CHECK(MakePlanner(o) != nullptr);
    CHECK(row.make(o) != nullptr);
    CHECK(row.plan_budget(o, 3, 1) > 0);
    CHECK(row.plan_budget(o, 3, 1) >= o.horizon);
    CHECK_FALSE(row.describe(o).empty());
    CHECK(std::string(row.budget_terms).find("planner.") != std::string::npos);
    CHECK(std::string(row.cost_terms).find("planner.") != std::string::npos);
    // A kind that takes no options of its own says which kinds do.
    if (row.fields.empty()) {
      for (const PlannerKindRow& other : PlannerKinds()) {
        if (!other.fields.empty()) CHECK(row.refused_hint.find(other.name) != std::string::npos);
      }
    }
  }
  // CEM's budget is its iterations' passes over the population.
  PlannerOptions cem;
  cem.kind = PlannerOptions::Kind::kCem;
  cem.cem.iterations = 7;
  CHECK(PlannerKindOf(cem.kind).plan_budget(cem, 3, 1) ==
        int64_t{7} * cem.population * cem.horizon);
}

TEST_CASE("planner kinds: the CEM options are nested and keep their wire names", "[kinds]") {
  PlannerOptions o;
  o.kind = PlannerOptions::Kind::kCem;
  o.cem.elites = o.population + 1;
  const Issue issue = o.Validate();
  REQUIRE(issue);
  CHECK(issue->field == "elites");
  // Another kind ignores them.
  o.kind = PlannerOptions::Kind::kRandomShooting;
  CHECK_FALSE(o.Validate());
}

TEST_CASE("model and agent kinds: names round trip and the lists name every kind", "[kinds]") {
  for (const ModelKindRow& row : kModelKinds) {
    const char* name = ModelKindName(row.kind);
    CAPTURE(name);
    CHECK(ParseModelKind(name) == row.kind);
    CHECK(IsSparse(row.kind) == row.sparse);
    CHECK(ModelKindList().find(name) != std::string::npos);
  }
  CHECK(ModelKindList() == "sindy, ls or nn");
  for (ModelForm f : kModelForms) CHECK(ParseModelForm(ModelFormName(f)) == f);
  CHECK(ModelFormList() == "explicit or mass_matrix");
  for (const AgentKindRow& row : kAgentKinds) {
    const char* name = AgentKindName(row.kind);
    CAPTURE(name);
    CHECK(ParseAgentKind(name) == row.kind);
    CHECK(AgentKindList().find(name) != std::string::npos);
    if (row.options) CHECK(AgentRefusedHint(AgentKind::kMbrl).find(name) != std::string::npos);
  }
  CHECK(AgentKindList() == "mbrl, dqn or dyna");
  CHECK(AgentRefusedHint(AgentKind::kMbrl) ==
        " for agent.kind mbrl (only dqn and dyna take options)");
}

}  // namespace
}  // namespace sindyrl
