// Sessions: create (defaults, round trip, validation), list, get, delete.

#include <catch2/catch.hpp>
#include <regex>
#include <set>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

json Minimal() {
  return json::parse(R"({
    "state_names": ["p", "v"],
    "action_names": ["u"],
    "dt": 0.1,
    "action_bounds": {"low": [-1], "high": [1]},
    "cost": {"terms": [{"state": "p"}]}
  })");
}

json WithoutState(json session) {
  for (const char* key : {"id", "buffer_size", "model_version", "created_at"}) session.erase(key);
  return session;
}

}  // namespace

TEST_CASE("create fills in every default and answers the session object", "[sessions]") {
  Daemon d;
  const Reply r = d.Post("/v1/sessions", Minimal());
  INFO(r.text);
  REQUIRE(r.status == 201);
  const json& s = r.body;
  CHECK(std::regex_match(s["id"].get<std::string>(), std::regex("[0-9a-f]{16}")));
  CHECK(r.Header("Location") == "/v1/sessions/" + s["id"].get<std::string>());
  CHECK(std::regex_match(s["created_at"].get<std::string>(),
                         std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)")));
  CHECK(s["buffer_size"] == 0);
  CHECK(s["model_version"] == 0);
  const json expected = json::parse(R"({
    "name": "",
    "state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
    "action_bounds": {"low": [-1.0], "high": [1.0]},
    "angles": [],
    "model": {"kind": "sindy", "form": "explicit", "derivative": "forward",
              "library": {"polynomial_degree": 2, "include_bias": true, "terms": [],
                          "angle_identities": "keep", "dropped": []},
              "optimizer": {"threshold": 0.1, "alpha": 0.05, "max_iter": 20,
                            "normalize_columns": false, "unbias": true}},
    "buffer": {"capacity": 100000},
    "refit": {"every": 25, "window": 400, "min_samples": 100},
    "planner": {"kind": "random_shooting", "horizon": 30, "population": 500, "seed": 1,
                "integrator": "euler"},
    "cost": {"terms": [{"state": "p", "target": 0.0, "weight": 1.0}]},
    "agent": {"kind": "mbrl"},
    "history_limit": 50
  })");
  CHECK(WithoutState(s) == expected);
}

TEST_CASE("defaults of the ls model and the cem planner", "[sessions]") {
  Daemon d;
  json config = Minimal();
  config["model"] = {{"kind", "ls"}};
  config["planner"] = {{"kind", "cem"}};
  const Reply r = d.Post("/v1/sessions", config);
  INFO(r.text);
  REQUIRE(r.status == 201);
  CHECK(r.body["model"]["optimizer"] == json{{"alpha", 1e-4}});
  CHECK(r.body["planner"] == json::parse(R"({"kind": "cem", "horizon": 30, "population": 500,
      "seed": 1, "integrator": "euler", "iterations": 5, "elites": 0, "alpha": 0.1,
      "init_std": 0.5, "min_std": 0.0})"));
}

TEST_CASE("the configuration round-trips: posting it back gives the same session", "[sessions]") {
  Daemon d;
  json config = json::parse(R"JSON({
    "name": "everything",
    "state_names": ["cos_th", "sin_th", "thdot"], "action_names": ["u", "w"], "dt": 0.02,
    "action_bounds": {"low": [-4, 0], "high": [4, 0.5]},
    "angles": [{"cos": "cos_th", "sin": "sin_th"}],
    "model": {"kind": "sindy",
              "library": {"polynomial_degree": 1, "include_bias": false,
                          "terms": ["sin_th*thdot", "cos(thdot)", "u^2"]
}
, "optimizer" : {
  "threshold" : 0.02, "alpha" : 0.001, "max_iter" : 7, "normalize_columns" : true, "unbias" : false
}
}
, "buffer" : {"capacity" : 5000},
             "refit" : {"every" : 0, "window" : 0, "min_samples" : 10},
                       "planner" : {
                         "kind" : "cem",
                         "horizon" : 12,
                         "population" : 64,
                         "seed" : 18446744073709551615,
                         "iterations" : 3,
                         "elites" : 8,
                         "alpha" : 0.2,
                         "init_std" : 0.3,
                         "min_std" : 0.01
                       },
                                   "cost"
    : {
      "terms" : [
        {
          "angle" : {"cos" : "cos_th", "sin" : "sin_th"},
          "target" : 3.141592653589793,
          "weight" : 1.0
        },
        {
          "state" : "thdot",
          "reference" :
              {"sine" : {"amplitude" : 0.5, "period" : 10, "phase" : 0.1, "offset" : 0.2}},
          "weight" : 0.1
        },
        {"action" : "w", "weight" : 0.001}
      ]
    },
      "agent" : {"kind" : "mbrl"},
                "history_limit" : 7
})JSON");
  const Reply first = d.Post("/v1/sessions", config);
  INFO(first.text);
  REQUIRE(first.status == 201);
  const Reply second = d.Post("/v1/sessions", WithoutState(first.body));
  INFO(second.text);
  REQUIRE(second.status == 201);
  CHECK(WithoutState(first.body) == WithoutState(second.body));
  CHECK(first.body["id"] != second.body["id"]);
  CHECK(first.body["planner"]["seed"].get<uint64_t>() == 18446744073709551615ULL);
  CHECK(first.body["model"]["library"]["polynomial_degree"] == 1);
  // A library of explicit terms only has no polynomial degree.
  config["model"]["library"] = {{"terms", {"1", "sin_th", "u"}}};
  const Reply terms_only = d.Post("/v1/sessions", config);
  REQUIRE(terms_only.status == 201);
  CHECK(terms_only.body["model"]["library"]["polynomial_degree"].is_null());
  const Reply again = d.Post("/v1/sessions", WithoutState(terms_only.body));
  REQUIRE(again.status == 201);
  CHECK(WithoutState(again.body) == WithoutState(terms_only.body));
}

TEST_CASE("a repeated key, a long name and an out-of-range integer are named and create nothing",
          "[sessions]") {
  Daemon d;
  const std::string minimal = Minimal().dump();
  const std::string twice = minimal.substr(0, minimal.size() - 1) + R"(, "dt": 0.2})";
  Reply r = d.PostText("/v1/sessions", twice);
  CHECK(r.status == 400);
  CHECK(r.Code() == "invalid_argument");
  CHECK(r.Message() == "dt is given more than once; each key may appear once per object");
  json named = Minimal();
  std::string theta;
  for (int i = 0; i < 200; ++i) theta += "θ";  // 200 characters, 400 bytes
  named["name"] = theta;
  CHECK(d.Post("/v1/sessions", named).status == 201);
  named["name"] = theta + theta;
  r = d.Post("/v1/sessions", named);
  CHECK(r.status == 400);
  CHECK(r.Message() == "name is longer than 256 characters");
  json wide = Minimal();
  wide["planner"] = {{"horizon", 10000000000LL}};
  r = d.Post("/v1/sessions", wide);
  CHECK(r.status == 400);
  CHECK(r.Message() == "planner.horizon must be an integer from 1 to 1000, got 10000000000");
  CHECK(d.Get("/v1/sessions").body["sessions"].size() == 1);
}

TEST_CASE("list and get and delete", "[sessions]") {
  Daemon d;
  CHECK(d.Get("/v1/sessions").body == json{{"sessions", json::array()}});
  json a = Minimal();
  a["name"] = "a";
  json b = Minimal();
  b["name"] = "b";
  b["model"] = {{"kind", "ls"}};
  const std::string id_a = d.CreateSession(a);
  const std::string id_b = d.CreateSession(b);
  const Reply list = d.Get("/v1/sessions");
  REQUIRE(list.status == 200);
  REQUIRE(list.body["sessions"].size() == 2);
  const json& first = list.body["sessions"][0];
  CHECK(first["id"] == id_a);  // creation order
  CHECK(first["name"] == "a");
  CHECK(first["kind"] == "sindy");
  CHECK(first["buffer_size"] == 0);
  CHECK(first["model_version"] == 0);
  CHECK(first["created_at"].is_string());
  CHECK(first["agent"] == "mbrl");
  CHECK(first["last_refit_at"].is_null());
  CHECK(first["act_latency"]["count"] == 0);
  CHECK(first.size() == 9);
  CHECK(list.body["sessions"][1]["kind"] == "ls");

  const Reply got = d.Get("/v1/sessions/" + id_b);
  REQUIRE(got.status == 200);
  CHECK(got.body["id"] == id_b);
  CHECK(got.body["model"]["kind"] == "ls");

  const Reply deleted = d.Delete("/v1/sessions/" + id_a);
  CHECK(deleted.status == 204);
  CHECK(deleted.text.empty());
  CHECK(d.Get("/v1/sessions/" + id_a).status == 404);
  CHECK(d.Delete("/v1/sessions/" + id_a).status == 404);
  CHECK(d.Post("/v1/sessions/" + id_a + "/act", {{"x", {0, 0}}}).status == 404);
  const Reply after = d.Get("/v1/sessions");
  REQUIRE(after.body["sessions"].size() == 1);
  CHECK(after.body["sessions"][0]["id"] == id_b);
}

TEST_CASE("session ids are unique and random and URL-safe", "[sessions]") {
  Daemon d;
  std::set<std::string> ids;
  for (int i = 0; i < 20; ++i) ids.insert(d.CreateSession(Minimal()));
  CHECK(ids.size() == 20);
  for (const auto& id : ids) CHECK(std::regex_match(id, std::regex("[0-9a-f]{16}")));
}

TEST_CASE("a bad configuration is 400 invalid_argument naming the field and creates nothing",
          "[sessions]") {
  Daemon d;
  struct Case {
    std::string patch;  // a JSON merge patch applied to Minimal()
    std::string message;
  };
  const std::vector<Case> cases = {
      {R"({"state_names": null})", "state_names is required"},
      {R"({"cost": null})", "cost is required"},
      {R"({"dt": "0.1"})", "dt must be a number, not a string"},
      {R"({"dt": 0})", "dt must be > 0"},
      {R"({"dt": -1e300})", "dt must be > 0"},
      {R"({"dtt": 1})", "dtt is not a known field"},
      {R"({"model": {"optimizer": {"treshold": 0.1}}})",
       "model.optimizer.treshold is not a known field"},
      {R"({"model": {"kind": "ls", "optimizer": {"threshold": 0.1}}})",
       "model.optimizer.threshold is not a known field for model.kind ls"},
      {R"({"model": {"kind": "nn", "optimizer": {"alpha": 1}}})",
       "model.optimizer does not apply to model.kind nn"},
      {R"({"model": {"kind": "gp"}})", "model.kind must be sindy, ls or nn"},
      {R"({"agent": {"kind": "dqn", "gamma": 1}})", "agent.gamma must be in [0, 1)"},
      {R"({"agent": {"kind": "ppo"}})", "agent.kind must be mbrl, dqn or dyna"},
      {R"({"action_bounds": {"low": [-1, -2]}})",
       "action_bounds.low has 2 values; this session's action has 1"},
      {R"({"action_bounds": {"low": [1]}})",
       "action_bounds.low[0] must be below action_bounds.high[0]"},
      {R"({"action_bounds": {"high": ["1"]}})",
       "action_bounds.high[0] must be a number, not a string"},
      {R"({"action_bounds": {"mid": [0]}})", "action_bounds.mid is not a known field"},
      {R"({"action_bounds": {"low": [-1e308], "high": [1e308]}})",
       "action_bounds.high[0] - action_bounds.low[0] overflows"},
      {R"({"state_names": ["p", "p"]})", "state_names[1] ('p') repeats a name"},
      {R"({"state_names": ["p", ""]})", "state_names[1] must not be empty"},
      {R"({"state_names": ["p", "v x"]})", "state_names[1] ('v x') must be a name"},
      {R"({"state_names": []})", "state_names must name at least one component"},
      {R"({"state_names": "p"})", "state_names must be an array, not a string"},
      {R"({"action_names": ["p"]})", "action_names[0] ('p') repeats a name"},
      {R"({"angles": [{"cos": "p", "sin": "z"}]})",
       "angles[0].sin ('z') is not one of state_names"},
      {R"({"angles": [{"cos": "p", "sin": "p"}]})", "angles[0].cos and angles[0].sin must differ"},
      {R"({"planner": {"population": 3.7}})", "planner.population must be an integer"},
      {R"({"planner": {"horizon": 0}})",
       "planner.horizon must be an integer from 1 to 1000, got 0"},
      {R"({"planner": {"seed": -1}})", "planner.seed must be an integer from 0"},
      {R"({"planner": {"kind": "mpc"}})", "planner.kind must be random_shooting, cem or ilqr"},
      {R"({"planner": {"iterations": 3}})",
       "planner.iterations is not a known field for planner.kind random_shooting"},
      {R"({"planner": {"kind": "cem", "elites": 1000}})", "planner.elites"},
      {R"({"planner": {"population": 1000000, "horizon": 1000}})",
       "planner.population × planner.horizon"},
      {R"({"model": {"library": {"polynomial_degree": 7}}})", "model.library.polynomial_degree"},
      {R"({"model": {"library": {"terms": ["p^"]}}})", "model.library.terms[0]"},
      {R"({"model": {"library": {"terms": ["q"]}}})", "model.library.terms[0]"},
      {R"({"model": {"library": {"polynomial_degree": 1, "terms": ["v"]}}})",
       "model.library.terms[0] ('v') duplicates"},
      {R"({"model": {"library": {"include_bias": 1}}})",
       "model.library.include_bias must be true or false"},
      {R"({"model": {"optimizer": {"max_iter": 0}}})", "model.optimizer.max_iter"},
      {R"({"model": {"optimizer": {"threshold": -1}}})", "model.optimizer.threshold"},
      {R"({"buffer": {"capacity": 0}})", "buffer.capacity must be an integer >= 1, got 0"},
      {R"({"refit": {"every": -1}})", "refit.every must be an integer >= 0, got -1"},
      {R"({"refit": {"window": 1.5}})", "refit.window must be an integer"},
      {R"({"history_limit": 0})", "history_limit must be an integer >= 1, got 0"},
      {R"({"cost": {"terms": []}})", "cost.terms must hold at least one term"},
      {R"({"cost": {"terms": [{"state": "q"}]}})",
       "cost.terms[0].state ('q') is not one of state_names"},
      {R"({"cost": {"terms": [{"action": "w"}]}})",
       "cost.terms[0].action ('w') is not one of action_names"},
      {R"({"cost": {"terms": [{"state": "p", "action": "u"}]}})",
       "cost.terms[0] has both state and action"},
      {R"({"cost": {"terms": [{"weight": 1}]}})",
       "cost.terms[0] must have one of state, angle or action"},
      {R"({"cost": {"terms": [{"state": "p", "targt": 1}]}})",
       "cost.terms[0].targt is not a known field"},
      {R"({"cost": {"terms": [{"state": "p", "weight": -1}]}})",
       "cost.terms[0].weight must be >= 0"},
      {R"({"cost": {"terms": [{"state": "p", "reference": {"sine": {"period": 0}}}]}})",
       "cost.terms[0].reference.sine.period must be > 0"},
      {R"({"cost": {"terms": [{"angle": {"cos": "p", "sin": "w"}}]}})",
       "cost.terms[0].angle.sin ('w') is not one of state_names"},
  };
  for (const Case& c : cases) {
    json config = Minimal();
    config.merge_patch(json::parse(c.patch));
    CAPTURE(c.patch);
    const Reply r = d.Post("/v1/sessions", config);
    INFO(r.text);
    CHECK(r.status == 400);
    CHECK(r.Code() == "invalid_argument");
    CHECK(r.Message().find(c.message) != std::string::npos);
  }
  // Too many features for the library: 11 variables at degree 6.
  json big = Minimal();
  big["state_names"] = {"a", "b", "c", "d", "e", "f", "g", "h", "i", "j"};
  big["cost"] = {{"terms", {{{"state", "a"}}}}};
  big["model"] = {{"library", {{"polynomial_degree", 6}}}};
  const Reply r = d.Post("/v1/sessions", big);
  CHECK(r.status == 400);
  CHECK(r.Message().find("model.library gives 12376 features") != std::string::npos);
  CHECK(d.Get("/v1/sessions").body["sessions"].empty());
}
