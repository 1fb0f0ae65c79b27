// A dyna session (agent.kind dyna) on a daemon with --data-dir: its trained policy is stored
// with the session and served as it was after a restart (GET .../policy, act bit for bit, the
// policy event's id), also from a snapshot after compaction.

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

struct DataDir {
  std::string path = MakeTempDir();
  ~DataDir() { RemoveDir(path); }
};

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

// The example pendulum with a policy trained by gradient in the request that refits.
json DynaPendulum() {
  json c = json::parse(
      ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_session.json"));
  c["refit"] = {{"every", 0}, {"window", 0}, {"min_samples", 0}};
  c["planner"] = {{"kind", "random_shooting"}, {"horizon", 8}, {"population", 32}, {"seed", 1}};
  c["agent"] = {{"kind", "dyna"},
                {"policy", {{"trainer", "gradient"}, {"train", "sync"}, {"steps_per_fit", 20000}}}};
  return c;
}

json PendulumTransitions() {
  return json::parse(
      ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_transitions.json"));
}

// What a client sees of the policy: GET .../policy and the actions at a few states.
json View(Daemon& d, const std::string& id) {
  json v;
  const Reply p = d.Get(S(id, "/policy"));
  INFO(p.text);
  REQUIRE(p.status == 200);
  v["policy"] = p.body;
  for (const json& x : {json{1.0, 0.0, 0.0}, json{-0.6, 0.8, 1.5}, json{0.0, -1.0, -3.0}}) {
    const Reply a = d.Post(S(id, "/act"), {{"x", x}, {"t", 0.0}});
    INFO(a.text);
    REQUIRE(a.status == 200);
    v["act"].push_back(a.body);
  }
  return v;
}

}  // namespace

TEST_CASE("a restarted daemon serves a dyna session's policy as it was", "[persistence][dyna]") {
  // 0: never compacted (the log's policy record); 1 byte: a snapshot after every change.
  const std::string snapshot_bytes = GENERATE("0", "1");
  CAPTURE(snapshot_bytes);
  DataDir dir;
  const std::vector<std::string> args = {"--data-dir", dir.path, "--snapshot-bytes",
                                         snapshot_bytes};
  std::string id;
  json before;
  {
    Daemon d(args);
    id = d.CreateSession(DynaPendulum());
    REQUIRE(d.Post(S(id, "/transitions"), PendulumTransitions()).status == 200);
    for (int i = 0; i < 2; ++i) {
      const Reply r = d.Post(S(id, "/refit"), json::object());
      INFO(r.text);
      REQUIRE(r.status == 200);
    }
    before = View(d, id);
    CHECK(d.process().Stop(SIGTERM) == 0);
  }
  CHECK(before["policy"]["policy_version"] == 2);
  CHECK(before["policy"]["model_version"] == 2);
  CHECK(before["policy"]["training"]["history"].size() == 2);
  for (const json& a : before["act"]) {
    CHECK(a["source"] == "policy");
    CHECK(a["policy_version"] == 2);
  }

  Daemon d(args);
  const json after = View(d, id);
  CHECK(after["policy"] == before["policy"]);
  CHECK(after["act"] == before["act"]);  // the numbers in JSON round-trip: the same bits
  // And it trains on from there: the next refit's policy is version 3, with the history kept.
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  const Reply p = d.Get(S(id, "/policy"));
  REQUIRE(p.status == 200);
  CHECK(p.body["policy_version"] == 3);
  REQUIRE(p.body["training"]["history"].size() == 3);
  CHECK(p.body["training"]["history"][1] == before["policy"]["training"]["history"][1]);
}
