// The planner codec (codec/planner_codec.hpp) the daemon and the client share, over every row
// of the planner kind table: the options go to JSON and back, another kind's fields are refused
// with the kind's hint, an unknown kind's message lists every kind, the budget is positive.

#include <catch2/catch.hpp>
#include <string>

#include "codec/planner_codec.hpp"
#include "core/error.hpp"
#include "planner/planner_kinds.hpp"

namespace sindyrl {
namespace {

using nlohmann::json;

std::string ReadError(const json& planner) {
  PlannerOptions o;
  try {
    codec::ReadPlanner(planner, &o);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST_CASE("planner codec: every kind goes to JSON and back unchanged", "[codec][kinds]") {
  for (const PlannerKindRow& row : PlannerKinds()) {
    CAPTURE(row.name);
    for (const bool defaults : {true, false}) {
      PlannerOptions o;
      o.kind = row.kind;
      o.horizon = 17;
      o.population = 123;
      o.seed = 99;
      o.integrator = Integrator::kRk4;
      o.cem.iterations = 3;
      o.cem.alpha = 0.25;
      o.ilqr.iterations = 4;
      o.ilqr.warm_start = IlqrOptions::WarmStart::kPolicy;
      codec::PlannerJsonStyle style;
      style.defaults = defaults;
      const json j = codec::PlannerToJson(o, style);
      CHECK(j["kind"] == row.name);
      for (const char* f : row.fields) CHECK(j.contains(f));
      PlannerOptions back;
      codec::ReadPlanner(j, &back);
      CHECK(back.kind == o.kind);
      CHECK(codec::PlannerToJson(back, style) == j);
    }
  }
}

TEST_CASE("planner codec: the client's style leaves the contract's defaults out",
          "[codec][kinds]") {
  PlannerOptions o;
  codec::PlannerJsonStyle client;
  client.defaults = false;
  CHECK_FALSE(codec::PlannerToJson(o, client).contains("integrator"));
  CHECK(codec::PlannerToJson(o).contains("integrator"));
  CHECK_FALSE(codec::PlannerToJson(o).contains("uncertainty"));
  codec::PlannerJsonStyle ensemble;
  ensemble.uncertainty = true;
  CHECK(codec::PlannerToJson(o, ensemble)["uncertainty"]["mode"] == "aggregate");
}

TEST_CASE("planner codec: each kind refuses the others' fields and names every kind",
          "[codec][kinds]") {
  const std::string unknown = ReadError({{"kind", "nope"}});
  for (const PlannerKindRow& row : PlannerKinds()) {
    CAPTURE(row.name);
    CHECK(unknown.find(row.name) != std::string::npos);
    for (const PlannerKindRow& other : PlannerKinds()) {
      for (const char* f : other.fields) {
        bool own = false;
        for (const char* g : row.fields) own = own || std::string(f) == g;
        if (own) continue;
        const std::string e = ReadError({{"kind", row.name}, {f, 1}});
        CHECK(e == "planner." + std::string(f) + " is not a known field" + row.refused_hint);
      }
    }
  }
  CHECK(unknown == "planner.kind must be random_shooting, cem or ilqr, got \"nope\"");
  CHECK(ReadError({{"kind", "random_shooting"}, {"iterations", 2}}) ==
        "planner.iterations is not a known field for planner.kind random_shooting (only cem or "
        "ilqr takes it)");
  CHECK(ReadError({{"no_such_field", 1}}) == "planner.no_such_field is not a known field");
}

}  // namespace
}  // namespace sindyrl
