// The baselines through the API: model.kind nn (a network inside the planner) and agent.kind
// dqn (model-free), against a real daemon. Networks are small and fits short, to stay fast.

#include <catch2/catch.hpp>
#include <cmath>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

json WithoutState(json session) {
  for (const char* key : {"id", "buffer_size", "model_version", "created_at"}) session.erase(key);
  return session;
}

// LinearConfig with a small, quickly trained network.
json NnConfig(uint64_t seed = 1) {
  json c = LinearConfig();
  c["model"] = {{"kind", "nn"},
                {"nn", {{"hidden", {16}}, {"first_steps", 2000}, {"steps", 50}, {"seed", seed}}}};
  return c;
}

json DqnConfig(const json& agent) {
  json c = LinearConfig();
  c["agent"] = agent;
  c["agent"]["kind"] = "dqn";
  return c;
}

void CheckInvalid(const Reply& r, const std::string& message) {
  INFO(r.text);
  CHECK(r.status == 400);
  CHECK(r.Code() == "invalid_argument");
  CHECK(r.Message().find(message) != std::string::npos);
}

// The stage cost of LinearConfig: (p − 0.5)² + 0.01·u².
double LinearCost(double p, double u) { return (p - 0.5) * (p - 0.5) + 0.01 * u * u; }

}  // namespace

TEST_CASE("an nn session echoes model.nn with its defaults and round trips", "[baselines]") {
  Daemon d;
  json config = LinearConfig();
  config["model"] = {{"kind", "nn"}};
  const Reply r = d.Post("/v1/sessions", config);
  INFO(r.text);
  REQUIRE(r.status == 201);
  const json expected = json::parse(R"({"kind": "nn", "nn": {"hidden": [64, 64], "lr": 0.001,
      "batch_size": 64, "steps": 200, "first_steps": 1000, "init": "he_uniform", "seed": 1}})");
  CHECK(r.body["model"] == expected);
  CHECK(r.body["agent"] == json{{"kind", "mbrl"}});
  const Reply again = d.Post("/v1/sessions", WithoutState(r.body));
  REQUIRE(again.status == 201);
  CHECK(WithoutState(again.body) == WithoutState(r.body));
  const json list = d.Get("/v1/sessions").body["sessions"];
  REQUIRE(list.size() == 2);
  CHECK(list[0]["kind"] == "nn");
  CHECK(list[0]["agent"] == "mbrl");
}

TEST_CASE("a dqn session echoes agent with its defaults and round trips", "[baselines]") {
  Daemon d;
  json config = LinearConfig();
  config["agent"] = {{"kind", "dqn"}};
  const Reply r = d.Post("/v1/sessions", config);
  INFO(r.text);
  REQUIRE(r.status == 201);
  const json expected = json::parse(R"({"kind": "dqn", "hidden": [64, 64], "actions": 11,
      "epsilon_start": 1.0, "epsilon_decay": 0.995, "epsilon_min": 0.05,
      "buffer_capacity": 2000, "gamma": 0.95, "lr": 0.001, "batch_size": 32,
      "target_sync": 100, "loss": "huber", "observation": "state", "init": "he_uniform",
      "seed": 1})");
  CHECK(r.body["agent"] == expected);
  // model and planner are kept and echoed as given although the agent does not use them.
  CHECK(r.body["model"]["kind"] == "sindy");
  CHECK(r.body["planner"]["population"] == 64);
  const Reply again = d.Post("/v1/sessions", WithoutState(r.body));
  REQUIRE(again.status == 201);
  CHECK(WithoutState(again.body) == WithoutState(r.body));
  CHECK(d.Get("/v1/sessions").body["sessions"][0]["agent"] == "dqn");
}

TEST_CASE("bad nn and dqn configurations are 400 naming the field", "[baselines]") {
  Daemon d;
  struct Case {
    std::string patch;  // merge patch over LinearConfig()
    std::string message;
  };
  const std::vector<Case> cases = {
      {R"({"model": {"kind": "nn", "library": {"polynomial_degree": 1}, "optimizer": null}})",
       "model.library does not apply to model.kind nn"},
      {R"({"model": {"kind": "nn", "library": null}})",
       "model.optimizer does not apply to model.kind nn"},
      {R"({"model": {"kind": "nn", "library": null, "optimizer": null, "nn": {"hiden": [8]}}})",
       "model.nn.hiden is not a known field"},
      {R"({"model": {"nn": {"hidden": [8]}}})", "model.nn applies to model.kind nn only"},
      {R"({"model": {"kind": "gp"}})", "model.kind must be sindy, ls or nn"},
  };
  const std::vector<std::pair<json, std::string>> nn_cases = {
      {{{"hidden", json::array()}}, "model.nn.hidden must list 1 to 8"},
      {{{"hidden", {8, 0}}}, "model.nn.hidden[1] must be an integer from 1 to 1024, got 0"},
      {{{"hidden", {8.5}}}, "model.nn.hidden[0] must be an integer"},
      {{{"hidden", "64"}}, "model.nn.hidden must be an array"},
      {{{"lr", 0}}, "model.nn.lr must be a number in (0, 1]"},
      {{{"lr", "fast"}}, "model.nn.lr must be a number"},
      {{{"batch_size", 0}}, "model.nn.batch_size must be an integer from 1"},
      {{{"steps", -1}}, "model.nn.steps must be an integer from 0"},
      {{{"first_steps", 0}}, "model.nn.first_steps must be an integer from 1"},
      {{{"init", "zeros"}}, "model.nn.init must be he_uniform, he_normal"},
      {{{"seed", -1}}, "model.nn.seed must be an integer from 0"},
      {{{"hidden", {1024, 1024}}}, "model.nn.hidden gives a network of 1055746 parameters"},
      {{{"first_steps", 1000000}, {"batch_size", 65536}}, "model.nn.first_steps × "},
  };
  const std::vector<std::pair<json, std::string>> dqn_cases = {
      {{{"gama", 0.9}}, "agent.gama is not a known field"},
      {{{"hidden", {0}}}, "agent.hidden[0] must be an integer from 1 to 1024"},
      {{{"actions", 1}}, "agent.actions must be an integer from 2"},
      {{{"epsilon_start", 1.5}}, "agent.epsilon_start must be in [0, 1]"},
      {{{"epsilon_min", 0.5}, {"epsilon_start", 0.1}}, "agent.epsilon_min must be in [0,"},
      {{{"epsilon_decay", 0}}, "agent.epsilon_decay must be in (0, 1]"},
      {{{"buffer_capacity", 0}}, "agent.buffer_capacity must be an integer from 1"},
      {{{"gamma", 1}}, "agent.gamma must be in [0, 1)"},
      {{{"lr", -1}}, "agent.lr must be a number in (0, 1]"},
      {{{"batch_size", 64}, {"buffer_capacity", 32}}, "agent.batch_size must be an integer from 1"},
      {{{"target_sync", 0}}, "agent.target_sync must be an integer from 1"},
      {{{"loss", "l1"}}, "agent.loss must be huber or squared"},
      {{{"observation", "pixels"}}, "agent.observation must be state or state+reference"},
      {{{"observation", "state+reference"}},
       "agent.observation state+reference needs a cost term with a sine reference"},
      {{{"init", 3}}, "agent.init must be a string"},
      {{{"seed", 1.5}}, "agent.seed must be an integer"},
  };
  for (const Case& c : cases) {
    json config = LinearConfig();
    config.merge_patch(json::parse(c.patch));
    CAPTURE(c.patch);
    CheckInvalid(d.Post("/v1/sessions", config), c.message);
  }
  for (const auto& [nn, message] : nn_cases) {
    json config = NnConfig();
    config["model"]["nn"].update(nn);
    CAPTURE(nn);
    CheckInvalid(d.Post("/v1/sessions", config), message);
  }
  for (const auto& [agent, message] : dqn_cases) {
    CAPTURE(agent);
    CheckInvalid(d.Post("/v1/sessions", DqnConfig(agent)), message);
  }
  json config = LinearConfig();
  config["agent"] = {{"kind", "mbrl"}, {"gamma", 0.9}};
  CheckInvalid(d.Post("/v1/sessions", config),
               "agent.gamma is not a known field for agent.kind mbrl");
  config["agent"] = {{"kind", "ppo"}};
  CheckInvalid(d.Post("/v1/sessions", config), "agent.kind must be mbrl, dqn or dyna");
  config = DqnConfig(json::object());
  config["action_names"] = {"u", "w"};
  config["action_bounds"] = {{"low", {-1, -1}}, {"high", {1, 1}}};
  CheckInvalid(d.Post("/v1/sessions", config),
               "agent.kind dqn supports exactly one action; action_names has 2");
  config = NnConfig();
  config["model"]["nn"]["hidden"] = {700, 700};  // 494,902 parameters
  config["model"]["nn"]["first_steps"] = 100;
  CheckInvalid(d.Post("/v1/sessions", config), "lower history_limit");
  config["history_limit"] = 10;
  const Reply ok = d.Post("/v1/sessions", config);
  INFO(ok.text);
  CHECK(ok.status == 201);
  CHECK(d.Get("/v1/sessions").body["sessions"].size() == 1);
}

TEST_CASE("an nn refit reports the network and its training and no coefficients", "[baselines]") {
  Daemon d;
  const std::string id = d.CreateSession(NnConfig());
  // Before a fit: act explores, model and predict are not ready; one sample is too few.
  Reply r = d.Post(S(id, "/act"), {{"x", {0.0, 0.0}}});
  CHECK(r.body["source"] == "exploration");
  CHECK(d.Get(S(id, "/model")).Code() == "not_ready");
  CHECK(d.Post(S(id, "/predict"), {{"x", {0, 0}}, {"u", {{0}}}}).Code() == "not_ready");
  REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(1, 0.1, 5)).status == 200);
  r = d.Post(S(id, "/refit"), json::object());
  CHECK(r.status == 409);
  CHECK(r.Message().find("needs at least 2") != std::string::npos);

  REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(199, 0.1, 7)).status == 200);
  r = d.Post(S(id, "/refit"), json::object());
  INFO(r.text);
  REQUIRE(r.status == 200);
  const json& m = r.body["model"];
  CHECK(m["kind"] == "nn");
  CHECK(m["version"] == 1);
  CHECK(m["coefficients"].is_null());
  CHECK(m["features"].is_null());
  CHECK(m["equations"].is_null());
  CHECK(m["note"].get<std::string>().find("no feature library, coefficients") != std::string::npos);
  CHECK(m["network"]["architecture"] == "3-16-2 relu, linear output");
  CHECK(m["network"]["layers"] == json({3, 16, 2}));
  CHECK(m["network"]["parameters"] == 4 * 16 + 17 * 2);
  CHECK(m["network"]["init"] == "he_uniform");
  const json& fit = m["fit"];
  CHECK(fit["samples"] == 200);
  CHECK(fit["at_transition"] == 200);
  CHECK(fit["steps"] == 2000);
  CHECK(fit["total_steps"] == 2000);
  CHECK(fit["fit_index"] == 1);
  CHECK(fit["loss"].get<double>() < 0.1 * fit["initial_loss"].get<double>());
  REQUIRE(fit["rmse"].size() == 2);
  CHECK(fit["seconds"].get<double>() >= 0.0);
  CHECK_FALSE(fit.contains("nonzero"));
  CHECK(d.Get(S(id, "/model")).body == m);

  // The network learnt ṗ = v, v̇ = u: one Euler step of dt = 0.1 from (0.2, 0.1) under 0.5.
  r = d.Post(S(id, "/predict"), {{"x", {0.2, 0.1}}, {"u", {{0.5}, {0.5}}}});
  REQUIRE(r.status == 200);
  REQUIRE(r.body["states"].size() == 3);
  CHECK(r.body["states"][1][0].get<double>() == Approx(0.21).margin(0.01));
  CHECK(r.body["states"][1][1].get<double>() == Approx(0.15).margin(0.01));

  // A continued refit: fewer steps from the current weights.
  r = d.Post(S(id, "/refit"), {{"window", 100}});
  REQUIRE(r.status == 200);
  CHECK(r.body["model"]["version"] == 2);
  CHECK(r.body["model"]["fit"]["samples"] == 100);
  CHECK(r.body["model"]["fit"]["steps"] == 50);
  CHECK(r.body["model"]["fit"]["total_steps"] == 2050);
  CHECK(r.body["model"]["fit"]["fit_index"] == 2);
  const json history = d.Get(S(id, "/model/history")).body["models"];
  REQUIRE(history.size() == 2);
  for (const json& h : history) {
    CHECK(h["kind"] == "nn");
    CHECK(h["coefficients"].is_null());
    CHECK(h.contains("network"));
  }
}

TEST_CASE("an nn session plans through its network and agrees with predict", "[baselines]") {
  Daemon d;
  const std::string id = d.CreateSession(NnConfig());
  REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(200, 0.1, 11)).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  const Reply r = d.Post(S(id, "/act"), {{"x", {0.0, 0.0}}, {"t", 0.0}, {"return_plan", true}});
  INFO(r.text);
  REQUIRE(r.status == 200);
  CHECK(r.body["source"] == "planner");
  CHECK(r.body["model_version"] == 1);
  const json plan = r.body["plan"];
  REQUIRE(plan.size() == 10);  // LinearConfig's horizon
  CHECK(plan[0] == r.body["u"]);
  // The planner's expected cost is the cost of the predicted rollout of its plan.
  const Reply p = d.Post(S(id, "/predict"), {{"x", {0.0, 0.0}}, {"u", plan}});
  REQUIRE(p.status == 200);
  double cost = 0.0;
  for (size_t k = 0; k < plan.size(); ++k) {
    cost += LinearCost(p.body["states"][k][0].get<double>(), plan[k][0].get<double>());
  }
  CHECK(r.body["expected_cost"].get<double>() == Approx(cost).epsilon(1e-9));
  // Holding still costs 0.25 a step; the chosen plan must do better than that.
  CHECK(cost < 10 * 0.25);

  // step: one transition in, the planned action out; explore still gives an exploration.
  const json tr = EulerTransitions(1, 0.1, 12)["transitions"][0];
  const Reply s = d.Post(S(id, "/step"), {{"transition", tr}});
  REQUIRE(s.status == 200);
  CHECK(s.body["source"] == "planner");
  CHECK(s.body["accepted"] == 1);
  CHECK(d.Post(S(id, "/act"), {{"x", {0.0, 0.0}}, {"explore", true}}).body["source"] ==
        "exploration");
}

TEST_CASE("nn sessions train the same network for the same seed", "[baselines]") {
  Daemon d;
  auto fitted = [&](uint64_t seed) {
    const std::string id = d.CreateSession(NnConfig(seed));
    REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(120, 0.1, 3)).status == 200);
    const json fit = d.Post(S(id, "/refit"), json::object()).body["model"]["fit"];
    const json states =
        d.Post(S(id, "/predict"), {{"x", {0.3, -0.2}}, {"u", {{1}, {-1}, {0.5}}}}).body["states"];
    return std::make_pair(fit["loss"], states);
  };
  const auto a = fitted(4), b = fitted(4), c = fitted(5);
  CHECK(a.first == b.first);
  CHECK(a.second == b.second);
  CHECK(a.first != c.first);
  CHECK(a.second != c.second);
}

TEST_CASE("a dqn session acts epsilon-greedily on its action grid", "[baselines]") {
  Daemon d;
  // ε stays 1: every non-greedy action explores.
  std::string id = d.CreateSession(
      DqnConfig({{"hidden", {8}}, {"actions", 5}, {"epsilon_decay", 1.0}, {"epsilon_min", 1.0}}));
  const std::vector<double> grid = {-1.0, -0.5, 0.0, 0.5, 1.0};
  for (int i = 0; i < 20; ++i) {
    const Reply r = d.Post(S(id, "/act"), {{"x", {0.1, 0.2}}, {"t", 0.1 * i}});
    INFO(r.text);
    REQUIRE(r.status == 200);
    CHECK(r.body["source"] == "exploration");
    CHECK(r.body["model_version"] == 0);
    CHECK(r.body["expected_cost"].is_null());
    const double u = r.body["u"][0].get<double>();
    CHECK(std::any_of(grid.begin(), grid.end(), [u](double g) { return std::abs(u - g) < 1e-12; }));
  }
  // greedy: the policy's action, the same every time, ε unused.
  const json greedy = d.Post(S(id, "/act"), {{"x", {0.1, 0.2}}, {"greedy", true}}).body;
  CHECK(greedy["source"] == "policy");
  for (int i = 0; i < 3; ++i) {
    CHECK(d.Post(S(id, "/act"), {{"x", {0.1, 0.2}}, {"greedy", true}}).body == greedy);
  }
  CheckInvalid(d.Post(S(id, "/act"), {{"x", {0.1, 0.2}}, {"explore", true}}),
               "explore applies to agent.kind mbrl only");
  CheckInvalid(d.Post(S(id, "/act"), {{"x", {0.1}}}), "x has 1 values");

  // ε 0 from the start: the policy acts.
  id = d.CreateSession(DqnConfig({{"epsilon_start", 0.0}, {"epsilon_min", 0.0}}));
  for (int i = 0; i < 5; ++i) {
    CHECK(d.Post(S(id, "/act"), {{"x", {0.1 * i, 0.0}}}).body["source"] == "policy");
  }
}

TEST_CASE("a dqn session learns from transitions and reports its agent", "[baselines]") {
  Daemon d;
  const std::string id = d.CreateSession(DqnConfig({{"hidden", {8}},
                                                    {"epsilon_decay", 0.9},
                                                    {"batch_size", 4},
                                                    {"target_sync", 3},
                                                    {"buffer_capacity", 50}}));
  Reply r = d.Get(S(id, "/model"));
  INFO(r.text);
  REQUIRE(r.status == 200);
  CHECK(r.body["kind"] == "dqn");
  CHECK(r.body["coefficients"].is_null());
  CHECK(r.body["equations"].is_null());
  CHECK(r.body["note"].get<std::string>().find("learns no dynamics model") != std::string::npos);
  CHECK(r.body["agent"]["architecture"] == "2-8-11 relu, linear output");
  CHECK(r.body["agent"]["parameters"] == 3 * 8 + 9 * 11);
  CHECK(r.body["agent"]["transitions"] == 0);
  CHECK(r.body["agent"]["epsilon"] == 1.0);
  CHECK(r.body["agent"]["loss"].is_null());
  CHECK(r.body["agent"]["action_grid"].size() == 11);

  r = d.Post(S(id, "/transitions"), EulerTransitions(10, 0.1, 2));
  REQUIRE(r.status == 200);
  CHECK(r.body["accepted"] == 10);
  CHECK(r.body["buffer_size"] == 10);
  CHECK(r.body["model_version"] == 0);
  CHECK(r.body["refit"] == false);
  const json a = d.Get(S(id, "/model")).body["agent"];
  CHECK(a["transitions"] == 10);
  CHECK(a["buffer_size"] == 10);
  CHECK(a["epsilon"].get<double>() == Approx(std::pow(0.9, 10)).epsilon(1e-12));
  CHECK(a["gradient_steps"] == 7);  // one per transition from the 4th (a minibatch) on
  CHECK(a["target_syncs"] == 2);    // after gradient steps 3 and 6
  CHECK(a["loss"].is_number());
  CHECK(a["loss_function"] == "huber");
  CHECK(a["observation"] == "state");

  // No dynamics model: refit and predict are refused naming agent.kind; the history is empty.
  CheckInvalid(d.Post(S(id, "/refit"), json::object()), "agent.kind is dqn");
  CheckInvalid(d.Post(S(id, "/predict"), {{"x", {0, 0}}, {"u", {{0}}}}), "agent.kind is dqn");
  CHECK(d.Get(S(id, "/model/history")).body["models"] == json::array());

  // step: the transition is observed, the answer is the agent's.
  const json tr = EulerTransitions(1, 0.1, 9, 1.0)["transitions"][0];
  r = d.Post(S(id, "/step"), {{"transition", tr}, {"greedy", true}});
  REQUIRE(r.status == 200);
  CHECK(r.body["source"] == "policy");
  CHECK(r.body["buffer_size"] == 11);
  CHECK(d.Get(S(id, "/model")).body["agent"]["transitions"] == 11);
  // A bad batch changes nothing.
  json bad = EulerTransitions(3, 0.1, 4);
  bad["transitions"][2]["u"] = {0.1, 0.2};
  CheckInvalid(d.Post(S(id, "/transitions"), bad), "transitions[2].u has 2 values");
  CHECK(d.Get(S(id, "/model")).body["agent"]["transitions"] == 11);
}

TEST_CASE("a dqn agent observing the reference has the larger network", "[baselines]") {
  Daemon d;
  json config = DqnConfig({{"observation", "state+reference"}, {"hidden", {8}}});
  config["cost"]["terms"][0] = {{"state", "p"},
                                {"reference", {{"sine", {{"amplitude", 1}, {"period", 10}}}}}};
  const std::string id = d.CreateSession(config);
  const json a = d.Get(S(id, "/model")).body["agent"];
  CHECK(a["architecture"] == "4-8-11 relu, linear output");
  CHECK(a["observation"] == "state+reference");
}

TEST_CASE("dqn sessions with the same seed answer the same", "[baselines]") {
  Daemon d;
  auto episode = [&](uint64_t seed) {
    const std::string id =
        d.CreateSession(DqnConfig({{"hidden", {8}}, {"batch_size", 8}, {"seed", seed}}));
    json actions = json::array();
    // A short closed loop on ṗ = v, v̇ = u (exact Euler steps of dt = 0.1).
    double p = 0.1, v = 0.0;
    for (int k = 0; k < 40; ++k) {
      const Reply r = d.Post(S(id, "/act"), {{"x", {p, v}}, {"t", 0.1 * k}});
      REQUIRE(r.status == 200);
      const double u = r.body["u"][0].get<double>();
      actions.push_back({u, r.body["source"]});
      const json tr = {{"x", {p, v}}, {"u", {u}}, {"x_next", {p + 0.1 * v, v + 0.1 * u}}};
      REQUIRE(d.Post(S(id, "/transitions"), {{"transitions", {tr}}}).status == 200);
      p += 0.1 * v;
      v += 0.1 * u;
    }
    return std::make_pair(actions, d.Get(S(id, "/model")).body["agent"]);
  };
  const auto a = episode(7), b = episode(7), c = episode(8);
  CHECK(a.first == b.first);
  CHECK(a.second == b.second);
  CHECK(a.second["gradient_steps"] == 33);
  CHECK(a.first != c.first);
  CHECK(a.second["loss"] != c.second["loss"]);
}
