// Transitions, refits, the model and its history, act, predict and step, through the API.

#include <atomic>
#include <catch2/catch.hpp>
#include <set>
#include <thread>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

int64_t BufferSize(Daemon& d, const std::string& id) {
  return d.Get(S(id)).body["buffer_size"].get<int64_t>();
}

void Push(Daemon& d, const std::string& id, const json& transitions) {
  const Reply r = d.Post(S(id, "/transitions"), transitions);
  INFO(r.text);
  REQUIRE(r.status == 200);
}

void CheckInvalid(const Reply& r, const std::string& message) {
  INFO(r.text);
  CHECK(r.status == 400);
  CHECK(r.Code() == "invalid_argument");
  CHECK(r.Message().find(message) != std::string::npos);
}

}  // namespace

TEST_CASE("before the first fit model and predict are 409 not_ready and act explores", "[model]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  Reply r = d.Get(S(id, "/model"));
  CHECK(r.status == 409);
  CHECK(r.Code() == "not_ready");
  r = d.Post(S(id, "/predict"), {{"x", {0, 0}}, {"u", {{0}}}});
  CHECK(r.status == 409);
  CHECK(r.Code() == "not_ready");
  r = d.Post(S(id, "/refit"), json::object());
  CHECK(r.status == 409);
  CHECK(r.Code() == "not_ready");
  INFO(r.text);
  CHECK(r.Message().find("feature") != std::string::npos);
  CHECK(r.Message().find(" 4") != std::string::npos);  // the linear library's size
  r = d.Get(S(id, "/model/history"));
  CHECK(r.status == 200);
  CHECK(r.body["models"] == json::array());

  // Exploration: uniform within the bounds, no expected cost.
  std::set<double> seen;
  for (int i = 0; i < 50; ++i) {
    r = d.Post(S(id, "/act"), {{"x", {0.1, 0.2}}, {"t", 0.5}});
    REQUIRE(r.status == 200);
    CHECK(r.body["source"] == "exploration");
    CHECK(r.body["model_version"] == 0);
    CHECK(r.body["expected_cost"].is_null());
    REQUIRE(r.body["u"].size() == 1);
    const double u = r.body["u"][0];
    CHECK(u >= -1.0);
    CHECK(u <= 1.0);
    seen.insert(u);
  }
  CHECK(seen.size() == 50);
}

TEST_CASE("a failed batch stores nothing and names the field", "[model]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  json batch = EulerTransitions(6, 0.1, 1);
  batch["transitions"][5]["x"] = {1, 2, 3};
  CheckInvalid(d.Post(S(id, "/transitions"), batch),
               "transitions[5].x has 3 values; this session's state has 2");
  batch = EulerTransitions(6, 0.1, 1);
  batch["transitions"][2]["u"] = {"0.5"};
  CheckInvalid(d.Post(S(id, "/transitions"), batch), "transitions[2].u[0] must be a number");
  batch = EulerTransitions(6, 0.1, 1);
  batch["transitions"][0].erase("x_next");
  CheckInvalid(d.Post(S(id, "/transitions"), batch), "transitions[0].x_next is required");
  batch = EulerTransitions(6, 0.1, 1);
  batch["transitions"][4]["xnext"] = {0, 0};
  CheckInvalid(d.Post(S(id, "/transitions"), batch), "transitions[4].xnext is not a known field");
  batch = EulerTransitions(6, 0.1, 1);
  batch["transitions"][3]["t"] = "now";
  CheckInvalid(d.Post(S(id, "/transitions"), batch), "transitions[3].t must be a number");
  CheckInvalid(d.PostText(S(id, "/transitions"),
                          R"({"transitions": [{"x": [0, 0], "u": [0], "x_next": [0, NaN]}]})"),
               "transitions[0].x_next[1] is NaN");
  CheckInvalid(d.Post(S(id, "/transitions"), {{"transitions", json::array()}}),
               "transitions must hold at least one transition");
  CheckInvalid(d.Post(S(id, "/transitions"), {{"transition", json::array()}}),
               "transition is not a known field");
  CheckInvalid(d.Post(S(id, "/transitions"), {{"transitions", {1}}}),
               "transitions[0] must be an object");
  CHECK(BufferSize(d, id) == 0);

  const Reply ok = d.Post(S(id, "/transitions"), EulerTransitions(6, 0.1, 1));
  REQUIRE(ok.status == 200);
  CHECK(ok.body ==
        json{{"accepted", 6}, {"buffer_size", 6}, {"model_version", 0}, {"refit", false}});
}

TEST_CASE("a refit recovers a known linear system with equations as PySINDy prints them",
          "[model]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  Push(d, id, EulerTransitions(50, 0.1, 7));
  const Reply refit = d.Post(S(id, "/refit"), json::object());
  INFO(refit.text);
  REQUIRE(refit.status == 200);
  const json& m = refit.body["model"];
  CHECK(m["version"] == 1);
  CHECK(m["kind"] == "sindy");
  CHECK(m["state_names"] == json{"p", "v"});
  CHECK(m["action_names"] == json{"u"});
  CHECK(m["features"] == json{"1", "p", "v", "u"});
  const double expected[2][4] = {{0, 0, 1, 0}, {0, 0, 0, 1}};
  REQUIRE(m["coefficients"].size() == 2);
  for (int i = 0; i < 2; ++i) {
    REQUIRE(m["coefficients"][i].size() == 4);
    for (int j = 0; j < 4; ++j) {
      CHECK(m["coefficients"][i][j].get<double>() == Approx(expected[i][j]).margin(1e-9));
    }
  }
  CHECK(m["equations"] == json{"(p)' =  1.000 v", "(v)' =  1.000 u"});
  const json& fit = m["fit"];
  CHECK(fit["samples"] == 50);
  CHECK(fit["at_transition"] == 50);
  CHECK(fit["nonzero"] == 2);
  CHECK(fit["iterations"].get<int>() >= 1);
  CHECK(fit["seconds"].get<double>() >= 0.0);
  REQUIRE(fit["rmse"].size() == 2);
  CHECK(fit["rmse"][0].get<double>() < 1e-9);

  const Reply model = d.Get(S(id, "/model"));
  REQUIRE(model.status == 200);
  CHECK(model.body == m);  // the same snapshot
  CHECK(d.Get(S(id)).body["model_version"] == 1);

  // The window: the most recent n transitions; fewer than the features is not_ready.
  Reply r = d.Post(S(id, "/refit"), {{"window", 20}});
  REQUIRE(r.status == 200);
  CHECK(r.body["model"]["fit"]["samples"] == 20);
  CHECK(r.body["model"]["version"] == 2);
  r = d.Post(S(id, "/refit"), {{"window", 3}});
  CHECK(r.status == 409);
  CHECK(r.Code() == "not_ready");
  CheckInvalid(d.Post(S(id, "/refit"), {{"window", -1}}), "window must be an integer from 0");
  CheckInvalid(d.Post(S(id, "/refit"), {{"windw", 5}}), "windw is not a known field");
  CHECK(d.Get(S(id)).body["model_version"] == 2);
}

TEST_CASE("an ls session fits ridge least squares on the same library", "[model]") {
  Daemon d;
  json config = LinearConfig();
  config["model"] = {{"kind", "ls"}, {"library", {{"polynomial_degree", 1}}}};
  const std::string id = d.CreateSession(config);
  Push(d, id, EulerTransitions(50, 0.1, 7));
  const Reply r = d.Post(S(id, "/refit"), json::object());
  INFO(r.text);
  REQUIRE(r.status == 200);
  const json& m = r.body["model"];
  CHECK(m["kind"] == "ls");
  CHECK(m["fit"]["iterations"] == 0);
  CHECK(m["coefficients"][0][2].get<double>() == Approx(1.0).margin(1e-3));
  CHECK(m["coefficients"][1][3].get<double>() == Approx(1.0).margin(1e-3));
  CHECK(m["coefficients"][0][1].get<double>() == Approx(0.0).margin(1e-3));
}

TEST_CASE("predict rolls the model forward: len(u) + 1 states by Euler steps", "[model]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  Push(d, id, EulerTransitions(50, 0.1, 11));
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  const Reply r = d.Post(S(id, "/predict"), {{"x", {0.1, -0.2}}, {"u", {{0.5}, {1}, {-1}}}});
  INFO(r.text);
  REQUIRE(r.status == 200);
  // ṗ = v, v̇ = u, dt = 0.1.
  const double expected[4][2] = {{0.1, -0.2}, {0.08, -0.15}, {0.065, -0.05}, {0.06, -0.15}};
  REQUIRE(r.body["states"].size() == 4);
  for (int k = 0; k < 4; ++k) {
    for (int i = 0; i < 2; ++i) {
      CHECK(r.body["states"][k][i].get<double>() == Approx(expected[k][i]).margin(1e-9));
    }
  }
  // Actions are clipped to the bounds ([-1, 1]), as act's and the environments' are.
  const Reply clipped = d.Post(S(id, "/predict"), {{"x", {0.1, -0.2}}, {"u", {{40}, {-7}}}});
  const Reply bounds = d.Post(S(id, "/predict"), {{"x", {0.1, -0.2}}, {"u", {{1}, {-1}}}});
  REQUIRE(clipped.status == 200);
  CHECK(clipped.body == bounds.body);
  CheckInvalid(d.Post(S(id, "/predict"), {{"x", {0, 0}}, {"u", {{0}, {0, 1}}}}),
               "u[1] has 2 values; this session's action has 1");
  CheckInvalid(d.Post(S(id, "/predict"), {{"x", {0, 0}}, {"u", json::array()}}),
               "u must hold at least one action");
  CheckInvalid(d.Post(S(id, "/predict"), {{"u", {{0}}}}), "x is required");
  CheckInvalid(d.Post(S(id, "/predict"), {{"x", {0, 0}}, {"u", {{0}}}, {"t", "0"}}),
               "t must be a number");
}

TEST_CASE("act after a fit plans within bounds and honours explore and return_plan", "[model]") {
  const std::string kind = GENERATE("random_shooting", "cem");
  CAPTURE(kind);
  Daemon d;
  json config = LinearConfig();
  config["planner"]["kind"] = kind;
  const std::string id = d.CreateSession(config);
  Push(d, id, EulerTransitions(50, 0.1, 5));
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);

  Reply r = d.Post(S(id, "/act"), {{"x", {0.0, 0.0}}, {"t", 1.0}});
  INFO(r.text);
  REQUIRE(r.status == 200);
  CHECK(r.body["source"] == "planner");
  CHECK(r.body["model_version"] == 1);
  CHECK(r.body["expected_cost"].is_number());
  CHECK_FALSE(r.body.contains("plan"));
  // The target p = 0.5 lies ahead: push towards it.
  CHECK(r.body["u"][0].get<double>() > 0.0);

  r = d.Post(S(id, "/act"), {{"x", {0.0, 0.0}}, {"return_plan", true}});
  REQUIRE(r.status == 200);
  REQUIRE(r.body["plan"].size() == 10);  // horizon × action_dim
  for (const auto& step : r.body["plan"]) {
    REQUIRE(step.size() == 1);
    CHECK(step[0].get<double>() >= -1.0);
    CHECK(step[0].get<double>() <= 1.0);
  }
  CHECK(r.body["plan"][0] == r.body["u"]);

  r = d.Post(S(id, "/act"), {{"x", {0.0, 0.0}}, {"explore", true}, {"greedy", false}});
  REQUIRE(r.status == 200);
  CHECK(r.body["source"] == "exploration");

  CheckInvalid(d.Post(S(id, "/act"), {{"x", {0.0}}}), "x has 1 values; this session's state has 2");
  CheckInvalid(d.Post(S(id, "/act"), {{"x", {0.0, 0.0}}, {"explore", 1}}),
               "explore must be true or false");
  CheckInvalid(d.Post(S(id, "/act"), {{"x", {0.0, 0.0}}, {"plan", true}}),
               "plan is not a known field");
}

TEST_CASE("same seed and same requests give the same actions in two sessions", "[model]") {
  const std::string kind = GENERATE("random_shooting", "cem");
  CAPTURE(kind);
  Daemon d;
  json config = LinearConfig();
  config["planner"]["kind"] = kind;
  json other = config;
  other["planner"]["seed"] = 4;
  const std::string a = d.CreateSession(config);
  const std::string b = d.CreateSession(config);
  const std::string c = d.CreateSession(other);
  for (const auto& id : {a, b, c}) {
    // Exploration first (before the fit), then planning.
    REQUIRE(d.Post(S(id, "/act"), {{"x", {0.3, 0.1}}}).status == 200);
    Push(d, id, EulerTransitions(40, 0.1, 9));
    REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  }
  bool differs = false;
  for (int k = 0; k < 5; ++k) {
    const json body = {{"x", {0.1 * k, -0.05 * k}}, {"t", 0.1 * k}, {"return_plan", true}};
    const Reply ra = d.Post(S(a, "/act"), body);
    const Reply rb = d.Post(S(b, "/act"), body);
    const Reply rc = d.Post(S(c, "/act"), body);
    REQUIRE(ra.status == 200);
    CHECK(ra.body == rb.body);
    differs = differs || ra.body["plan"] != rc.body["plan"];
  }
  CHECK(differs);
}

TEST_CASE("step answers exactly what transitions followed by act would", "[model]") {
  Daemon d;
  json config = LinearConfig();
  config["refit"] = {{"every", 10}, {"window", 0}, {"min_samples", 10}};
  const std::string a = d.CreateSession(config);
  const std::string b = d.CreateSession(config);
  const json warmup = EulerTransitions(9, 0.1, 3);
  Push(d, a, warmup);
  Push(d, b, warmup);
  const json more = EulerTransitions(3, 0.1, 21, 0.9);
  for (int k = 0; k < 3; ++k) {
    CAPTURE(k);
    const json tr = more["transitions"][k];
    const double t = tr["t"].get<double>() + 0.1;
    const Reply step = d.Post(S(a, "/step"), {{"transition", tr}, {"t", t}, {"return_plan", true}});
    INFO(step.text);
    REQUIRE(step.status == 200);
    const Reply push = d.Post(S(b, "/transitions"), {{"transitions", {tr}}});
    const Reply act = d.Post(S(b, "/act"), {{"x", tr["x_next"]}, {"t", t}, {"return_plan", true}});
    REQUIRE(push.status == 200);
    REQUIRE(act.status == 200);
    json combined = push.body;
    combined.update(act.body);
    CHECK(step.body == combined);
    // The 10th transition triggers the automatic refit before the action is planned.
    CHECK(step.body["refit"] == (k == 0));
    CHECK(step.body["source"] == "planner");
    CHECK(step.body["model_version"] == 1);
  }
  // Without t, the action is for the time of x_next: transition.t + dt.
  const json tr = EulerTransitions(1, 0.1, 5, 2.0)["transitions"][0];
  const Reply s1 = d.Post(S(a, "/step"), {{"transition", tr}});
  const Reply p1 = d.Post(S(b, "/transitions"), {{"transitions", {tr}}});
  const Reply a1 = d.Post(S(b, "/act"), {{"x", tr["x_next"]}, {"t", 2.1}});
  json combined = p1.body;
  combined.update(a1.body);
  CHECK(s1.body == combined);
}

TEST_CASE("an invalid step stores nothing and returns no action", "[model]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  json tr = EulerTransitions(1, 0.1, 3)["transitions"][0];
  json bad = tr;
  bad["x_next"] = {0, 0, 0};
  CheckInvalid(d.Post(S(id, "/step"), {{"transition", bad}, {"t", 0.1}}),
               "transition.x_next has 3 values; this session's state has 2");
  CheckInvalid(d.Post(S(id, "/step"), {{"transition", tr}, {"t", "soon"}}), "t must be a number");
  CheckInvalid(d.Post(S(id, "/step"), {{"transition", tr}, {"explore", "yes"}}),
               "explore must be true or false");
  tr.erase("t");
  CheckInvalid(d.Post(S(id, "/step"), {{"transition", tr}}),
               "t is required when transition.t is not given");
  CheckInvalid(d.Post(S(id, "/step"), {{"t", 0.1}}), "transition is required");
  CHECK(BufferSize(d, id) == 0);
  const Reply ok = d.Post(S(id, "/step"), {{"transition", tr}, {"t", 0.1}});
  REQUIRE(ok.status == 200);
  CHECK(ok.body["accepted"] == 1);
  CHECK(ok.body["source"] == "exploration");
  CHECK(BufferSize(d, id) == 1);
}

TEST_CASE("automatic refit after every `every` transitions once min_samples are stored",
          "[model]") {
  Daemon d;
  json config = LinearConfig();
  config["refit"] = {{"every", 10}, {"window", 0}, {"min_samples", 20}};
  const std::string id = d.CreateSession(config);
  struct Expect {
    int push;
    bool refit;
    int version;
    int buffer;
  };
  unsigned seed = 1;
  for (const Expect& e : {Expect{15, false, 0, 15}, Expect{5, true, 1, 20}, Expect{9, false, 1, 29},
                          Expect{1, true, 2, 30}, Expect{25, true, 3, 55}}) {
    CAPTURE(e.push, e.buffer);
    const Reply r = d.Post(S(id, "/transitions"), EulerTransitions(e.push, 0.1, seed++));
    REQUIRE(r.status == 200);
    CHECK(r.body["accepted"] == e.push);
    CHECK(r.body["refit"] == e.refit);
    CHECK(r.body["model_version"] == e.version);
    CHECK(r.body["buffer_size"] == e.buffer);
  }
  const Reply m = d.Get(S(id, "/model"));
  CHECK(m.body["fit"]["samples"] == 55);
  CHECK(m.body["fit"]["at_transition"] == 55);
}

TEST_CASE("the buffer keeps the most recent `capacity` transitions", "[model]") {
  Daemon d;
  json config = LinearConfig();
  config["buffer"] = {{"capacity", 30}};
  const std::string id = d.CreateSession(config);
  Push(d, id, EulerTransitions(50, 0.1, 2));
  CHECK(BufferSize(d, id) == 30);
  const Reply r = d.Post(S(id, "/refit"), json::object());
  REQUIRE(r.status == 200);
  CHECK(r.body["model"]["fit"]["samples"] == 30);
  CHECK(r.body["model"]["fit"]["at_transition"] == 50);
}

TEST_CASE("model history is bounded by history_limit with the oldest first", "[model]") {
  Daemon d;
  json config = LinearConfig();
  config["history_limit"] = 3;
  const std::string id = d.CreateSession(config);
  Push(d, id, EulerTransitions(30, 0.1, 2));
  for (int i = 0; i < 5; ++i) REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  const Reply r = d.Get(S(id, "/model/history"));
  INFO(r.text);
  REQUIRE(r.status == 200);
  CHECK(r.body["limit"] == 3);
  REQUIRE(r.body["models"].size() == 3);
  CHECK(r.body["models"][0]["version"] == 3);
  CHECK(r.body["models"][1]["version"] == 4);
  CHECK(r.body["models"][2]["version"] == 5);
  CHECK(r.body["models"][2]["equations"] == d.Get(S(id, "/model")).body["equations"]);
}

TEST_CASE("sessions are independent under concurrent requests and DELETE mid-use is safe",
          "[model]") {
  Daemon d({"--threads", "6"});
  std::atomic<int> failures{0};
  std::vector<std::thread> workers;
  for (int w = 0; w < 3; ++w) {
    workers.emplace_back([&d, &failures, w] {
      httplib::Client cli("127.0.0.1", d.port());
      cli.set_tcp_nodelay(true);
      cli.set_keep_alive(true);
      const auto post = [&cli](const std::string& path, const json& body) {
        auto r = cli.Post(path, body.dump(), "application/json");
        return r ? r->status : 0;
      };
      for (int round = 0; round < 4; ++round) {
        auto created = cli.Post("/v1/sessions", LinearConfig().dump(), "application/json");
        if (!created || created->status != 201) {
          ++failures;
          continue;
        }
        const std::string id = json::parse(created->body)["id"];
        if (post(S(id, "/transitions"), EulerTransitions(40, 0.1, w * 10 + round)) != 200)
          ++failures;
        if (post(S(id, "/refit"), json::object()) != 200) ++failures;
        // Another thread deletes while this one keeps acting: 200 or 404, nothing else.
        std::thread deleter([&d, id] {
          httplib::Client del("127.0.0.1", d.port());
          del.Delete(S(id));
        });
        for (int k = 0; k < 10; ++k) {
          const int status = post(S(id, "/act"), {{"x", {0.1, 0.0}}});
          if (status != 200 && status != 404) ++failures;
        }
        deleter.join();
        if (post(S(id, "/act"), {{"x", {0.1, 0.0}}}) != 404) ++failures;
      }
    });
  }
  for (auto& t : workers) t.join();
  CHECK(failures == 0);
  CHECK(d.Get("/v1/sessions").body["sessions"].empty());
  CHECK(d.Get("/healthz").status == 200);
}
