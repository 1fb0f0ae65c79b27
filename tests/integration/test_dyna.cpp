// agent.kind dyna through the API: the agent.policy echo, GET .../policy before and after a
// training (both trainers, sync and background), act served by the policy or guiding the
// planner, the weights, and the refusals that name the field and create nothing.

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

// The contract's pendulum, refit by hand, with a small planner and a small dyna policy.
json DynaConfig(const std::string& trainer) {
  json c = json::parse(R"({
    "name": "pendulum-dyna",
    "state_names": ["cos_th", "sin_th", "thdot"], "action_names": ["u"], "dt": 0.05,
    "action_bounds": {"low": [-4], "high": [4]},
    "angles": [{"cos": "cos_th", "sin": "sin_th"}],
    "model": {"kind": "sindy", "library": {"polynomial_degree": 2},
              "optimizer": {"threshold": 0.05, "alpha": 1e-4}},
    "refit": {"every": 0, "window": 0, "min_samples": 0},
    "planner": {"kind": "random_shooting", "horizon": 10, "population": 64, "seed": 1},
    "cost": {"terms": [
      {"angle": {"cos": "cos_th", "sin": "sin_th"}, "target": 3.141592653589793, "weight": 1.0},
      {"state": "thdot", "target": 0.0, "weight": 0.1},
      {"action": "u", "weight": 0.001}]}})");
  json policy = {{"trainer", trainer},
                 {"hidden", {16, 16}},
                 {"seed", 7},
                 {"train", "sync"},
                 {"rollout", {{"length", 50}}},
                 {"sparse", {{"library", {{"polynomial_degree", 2}}}}}};
  if (trainer == "ppo") {
    policy["steps_per_fit"] = 4000;
    policy["ppo"] = {{"batch", 1000}, {"minibatch", 100}, {"epochs", 3}};
  } else {
    policy["steps_per_fit"] = 20000;
    policy["gradient"] = {{"horizon", 20}, {"batch", 32}};
  }
  c["agent"] = {{"kind", "dyna"}, {"policy", policy}};
  return c;
}

// Random transitions of the damped pendulum θ'' = −9.81 sin θ − 0.1 θ' + u (Euler, dt 0.05),
// in short episodes from random angles so the fit sees the whole circle.
json PendulumTransitions(int n, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), action(-4.0, 4.0), rate(-2.0, 2.0);
  json list = json::array();
  double th = 0, w = 0, t = 0;
  for (int i = 0; i < n; ++i) {
    if (i % 20 == 0) {
      th = angle(gen);
      w = rate(gen);
    }
    const double u = action(gen);
    const json x = {std::cos(th), std::sin(th), w};
    const double a = -9.81 * std::sin(th) - 0.1 * w + u;
    th += 0.05 * w;
    w += 0.05 * a;
    list.push_back({{"x", x}, {"u", {u}}, {"x_next", {std::cos(th), std::sin(th), w}}, {"t", t}});
    t += 0.05;
  }
  return {{"transitions", list}};
}

void CheckInvalid(const Reply& r, const std::string& message) {
  INFO(r.text);
  CHECK(r.status == 400);
  CHECK(r.Code() == "invalid_argument");
  CHECK(r.Message().find(message) != std::string::npos);
}

// GET .../policy until it answers 200 or `seconds` pass.
Reply WaitForPolicy(Daemon& d, const std::string& id, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  Reply r = d.Get(S(id, "/policy"));
  while (r.status == 409 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    r = d.Get(S(id, "/policy"));
  }
  return r;
}

const json kState = {1.0, 0.0, 0.0};  // hanging down, at rest

}  // namespace

TEST_CASE("dyna: the session echoes agent.policy with every default", "[dyna]") {
  Daemon d;
  json config = DynaConfig("ppo");
  config["agent"] = {{"kind", "dyna"}};
  const std::string id = d.CreateSession(config);
  const Reply r = d.Get(S(id));
  INFO(r.text);
  REQUIRE(r.status == 200);
  CHECK(r.body["agent"] == json::parse(R"({"kind": "dyna", "policy": {
      "trainer": "ppo", "hidden": [64, 64], "activation": "tanh", "seed": 0,
      "train": "background", "steps_per_fit": 200000,
      "rollout": {"length": 200, "start": "buffer"},
      "ppo": {"learning_rate": 3e-4, "gamma": 0.99, "lambda": 0.95, "clip": 0.2,
              "batch": 4000, "minibatch": 128, "epochs": 30, "value_clip": 0.2,
              "grad_clip": 0.5, "value_coef": 0.5, "entropy_coef": 0.0},
      "gradient": {"horizon": 50, "batch": 64, "learning_rate": 1e-3, "gamma": 0.99},
      "act": "policy", "serve": "nn", "terminal": "value",
      "sparse": {"library": {"polynomial_degree": 3, "include_bias": true, "terms": [],
                             "angle_identities": "reduce"}}}})"));
  // The echo is a configuration the daemon takes back as it is.
  json again = r.body;
  for (const char* k : {"id", "buffer_size", "model_version", "created_at"}) again.erase(k);
  again["model"]["library"].erase("dropped");
  const std::string copy = d.CreateSession(again);
  CHECK(d.Get(S(copy)).body["agent"] == r.body["agent"]);
  const Reply list = d.Get("/v1/sessions");
  REQUIRE(list.status == 200);
  CHECK(list.body["sessions"][0]["agent"] == "dyna");
}

TEST_CASE("dyna: GET policy is 409 until a model is trained in, then reports the policy",
          "[dyna]") {
  const std::string trainer = GENERATE("gradient", "ppo");
  CAPTURE(trainer);
  Daemon d;
  const std::string id = d.CreateSession(DynaConfig(trainer));
  const Reply before = d.Get(S(id, "/policy"));
  INFO(before.text);
  CHECK(before.status == 409);
  CHECK(before.Code() == "not_ready");
  const Reply explore = d.Post(S(id, "/act"), {{"x", kState}});
  REQUIRE(explore.status == 200);
  CHECK(explore.body["source"] == "exploration");
  CHECK_FALSE(explore.body.contains("policy_version"));

  REQUIRE(d.Post(S(id, "/transitions"), PendulumTransitions(200, 3)).status == 200);
  CHECK(d.Get(S(id, "/policy")).status == 409);  // refit.every 0: no model yet
  const Reply refit = d.Post(S(id, "/refit"), json::object());
  INFO(refit.text);
  REQUIRE(refit.status == 200);

  // The model is the mbrl session's.
  const Reply model = d.Get(S(id, "/model"));
  REQUIRE(model.status == 200);
  CHECK(model.body["kind"] == "sindy");
  CHECK(model.body["equations"].size() == 3);

  // train: sync — the refit returned once the policy was trained.
  const Reply p = d.Get(S(id, "/policy"));
  INFO(p.text);
  REQUIRE(p.status == 200);
  CHECK(p.body["policy_version"] == 1);
  CHECK(p.body["model_version"] == 1);
  CHECK(p.body["trainer"] == trainer);
  CHECK(p.body["architecture"] ==
        json({{"hidden", {16, 16}}, {"activation", "tanh"}, {"inputs", 3}, {"outputs", 1}}));
  const json& training = p.body["training"];
  CHECK(training["iterations"].get<int64_t>() > 0);
  CHECK(training["surrogate_steps"].get<int64_t>() >= (trainer == "ppo" ? 4000 : 20000));
  CHECK(training["seconds"].get<double>() > 0);
  REQUIRE(training["history"].size() == 1);
  const json& h = training["history"][0];
  CHECK(h["policy_version"] == 1);
  CHECK(h["model_version"] == 1);
  CHECK(h["surrogate_return"] == training["surrogate_return"]);
  CHECK(h.contains("seconds"));
  CHECK_FALSE(p.body.contains("weights"));
  // The distilled policy over the states' degree-2 library.
  const json& sparse = p.body["sparse"];
  REQUIRE(sparse.is_object());
  for (const char* k :
       {"feature_names", "coefficients", "equations", "nonzero", "surrogate_return"}) {
    CAPTURE(k);
    CHECK(sparse.contains(k));
  }
  REQUIRE(sparse["coefficients"].size() == 1);
  CHECK(sparse["coefficients"][0].size() == sparse["feature_names"].size());
  REQUIRE(sparse["equations"].size() == 1);
  CHECK(sparse["equations"][0].get<std::string>().rfind("u", 0) == 0);

  const Reply act = d.Post(S(id, "/act"), {{"x", kState}});
  INFO(act.text);
  REQUIRE(act.status == 200);
  CHECK(act.body["source"] == "policy");
  CHECK(act.body["policy_version"] == 1);
  CHECK(act.body["model_version"] == 1);
  REQUIRE(act.body["u"].size() == 1);
  CHECK(std::fabs(act.body["u"][0].get<double>()) <= 4.0);
  const Reply step =
      d.Post(S(id, "/step"), {{"transition", PendulumTransitions(1, 9)["transitions"][0]}});
  INFO(step.text);
  REQUIRE(step.status == 200);
  CHECK(step.body["source"] == "policy");
  CHECK(step.body["policy_version"] == 1);

  // The weights: w is inputs × outputs, layer by layer.
  const Reply w = d.Get(S(id, "/policy?weights=true"));
  INFO(w.text);
  REQUIRE(w.status == 200);
  const json& weights = w.body["weights"];
  const std::vector<std::pair<int, int>> shapes = {{3, 16}, {16, 16}, {16, 1}};
  REQUIRE(weights["layers"].size() == shapes.size());
  for (size_t l = 0; l < shapes.size(); ++l) {
    CAPTURE(l);
    const json& layer = weights["layers"][l];
    REQUIRE(layer["w"].size() == static_cast<size_t>(shapes[l].first));
    for (const json& row : layer["w"]) CHECK(row.size() == static_cast<size_t>(shapes[l].second));
    CHECK(layer["b"].size() == static_cast<size_t>(shapes[l].second));
  }
  CHECK(weights["log_std"].size() == 1);
  CHECK(weights["obs_mean"].size() == 3);
  CHECK(weights["obs_std"].size() == 3);
  CHECK(weights.contains("value") == (trainer == "ppo"));
  if (trainer == "ppo") {
    const json& value = weights["value"]["layers"];
    REQUIRE(value.size() == 3);
    CHECK(value[0]["w"].size() == 3);
    CHECK(value[2]["b"].size() == 1);
  }
  CHECK(d.Get(S(id, "/policy?weights=false")).body == p.body);
  CheckInvalid(d.Get(S(id, "/policy?weights=yes")), "weights must be true or false");
  CheckInvalid(d.Get(S(id, "/policy?members=true")), "not a query parameter");

  // The next model trains the same policy further.
  REQUIRE(d.Post(S(id, "/transitions"), PendulumTransitions(40, 5)).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  const Reply next = d.Get(S(id, "/policy"));
  REQUIRE(next.status == 200);
  CHECK(next.body["policy_version"] == 2);
  CHECK(next.body["model_version"] == 2);
  CHECK(next.body["training"]["history"].size() == 2);
  CHECK(next.body["training"]["iterations"].get<int64_t>() > training["iterations"].get<int64_t>());
}

TEST_CASE("dyna: act guided plans with the policy's help once it is trained", "[dyna]") {
  Daemon d;
  json config = DynaConfig("gradient");
  config["agent"]["policy"]["act"] = "guided";
  config["agent"]["policy"]["serve"] = "sparse";
  const std::string id = d.CreateSession(config);
  REQUIRE(d.Post(S(id, "/transitions"), PendulumTransitions(200, 4)).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  REQUIRE(d.Get(S(id, "/policy")).status == 200);
  const Reply act = d.Post(S(id, "/act"), {{"x", kState}, {"return_plan", true}});
  INFO(act.text);
  REQUIRE(act.status == 200);
  CHECK(act.body["source"] == "planner");
  CHECK_FALSE(act.body.contains("policy_version"));
  CHECK(act.body["plan"].size() == 10);
  CHECK(act.body["expected_cost"].is_number());
}

TEST_CASE("dyna: train background publishes the policy after the refit returns", "[dyna]") {
  Daemon d;
  json config = DynaConfig("gradient");
  config["agent"]["policy"]["train"] = "background";
  const std::string id = d.CreateSession(config);
  REQUIRE(d.Post(S(id, "/transitions"), PendulumTransitions(200, 6)).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  const Reply p = WaitForPolicy(d, id, 60.0);
  INFO(p.text);
  REQUIRE(p.status == 200);
  CHECK(p.body["policy_version"] == 1);
  CHECK(p.body["model_version"] == 1);
  const Reply act = d.Post(S(id, "/act"), {{"x", kState}});
  REQUIRE(act.status == 200);
  CHECK(act.body["source"] == "policy");
  CHECK(act.body["policy_version"] == 1);
}

TEST_CASE("dyna: a bad agent.policy is 400 naming the field, and nothing is created", "[dyna]") {
  Daemon d;
  struct Case {
    const char* what;
    json patch;  // merged into agent.policy
    std::string message;
  };
  const std::vector<Case> cases = {
      {"clip", {{"ppo", {{"clip", 2}}}}, "agent.policy.ppo.clip"},
      {"trainer", {{"trainer", "x"}}, "agent.policy.trainer must be ppo or gradient"},
      {"unknown", {{"foo", 1}}, "agent.policy.foo is not a known field"},
      {"unknown ppo", {{"ppo", {{"value_hidden", {8}}}}}, "agent.policy.ppo.value_hidden"},
      {"start", {{"rollout", {{"start", "end"}}}}, "agent.policy.rollout.start"},
      {"length", {{"rollout", {{"length", 0}}}}, "agent.policy.rollout.length"},
      {"hidden", {{"hidden", {0}}}, "agent.policy.hidden[0]"},
      {"activation", {{"activation", "sigmoid"}}, "agent.policy.activation"},
      {"train", {{"train", "later"}}, "agent.policy.train"},
      {"steps", {{"steps_per_fit", 0}}, "agent.policy.steps_per_fit"},
      {"act", {{"act", "planner"}}, "agent.policy.act"},
      {"serve", {{"serve", "table"}}, "agent.policy.serve"},
      {"terminal", {{"terminal", "critic"}}, "agent.policy.terminal must be value or none"},
      {"horizon",
       {{"trainer", "gradient"}, {"gradient", {{"horizon", 0}}}},
       "agent.policy.gradient.horizon"},
      {"sparse field", {{"sparse", {{"thresholds", {0.1}}}}}, "agent.policy.sparse.thresholds"},
      {"sparse term",
       {{"sparse", {{"library", {{"terms", {"u"}}}}}}},
       "agent.policy.sparse.library.terms[0]"},
      {"sparse degree",
       {{"sparse", {{"library", {{"polynomial_degree", 99}}}}}},
       "agent.policy.sparse.library.polynomial_degree"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.what);
    json config = DynaConfig("ppo");
    config["agent"]["policy"].merge_patch(c.patch);
    CheckInvalid(d.Post("/v1/sessions", config), c.message);
  }
  json mbrl_field = DynaConfig("ppo");
  mbrl_field["agent"]["hidden"] = {8};
  CheckInvalid(d.Post("/v1/sessions", mbrl_field), "agent.hidden is not a known field");
  const Reply list = d.Get("/v1/sessions");
  REQUIRE(list.status == 200);
  CHECK(list.body["sessions"].empty());
}

TEST_CASE("dyna: a training past --max-train-cost is 429 naming steps_per_fit", "[dyna]") {
  Daemon d;
  json config = DynaConfig("ppo");
  config["agent"]["policy"] = {{"steps_per_fit", 100000000}};
  const Reply r = d.Post("/v1/sessions", config);
  INFO(r.text);
  CHECK(r.status == 429);
  CHECK(r.Code() == "resource_exhausted");
  CHECK(r.Message().find("agent.policy.steps_per_fit") != std::string::npos);
  CHECK(r.Message().find("--max-train-cost") != std::string::npos);
  // The defaults (steps_per_fit 200000, [64, 64]) pass the default limits.
  config["agent"] = {{"kind", "dyna"}};
  CHECK(d.Post("/v1/sessions", config).status == 201);
  Daemon tight({"--max-train-cost", "1000"});
  CHECK(tight.Post("/v1/sessions", config).status == 429);
}

TEST_CASE("dyna: GET policy of a session that trains none is 400 naming its agent.kind", "[dyna]") {
  Daemon d;
  json config = DynaConfig("ppo");
  config.erase("agent");
  const std::string id = d.CreateSession(config);
  CheckInvalid(d.Get(S(id, "/policy")), "agent.kind is mbrl");
  const Reply missing = d.Get(S("nope", "/policy"));
  CHECK(missing.status == 404);
}
