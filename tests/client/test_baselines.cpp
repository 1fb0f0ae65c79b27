// The nn and dqn agents of the client through a real sindyrld: session bodies, short closed
// loops, and dqn-ref-trained's training episodes.

#include <catch2/catch.hpp>
#include <cmath>
#include <nlohmann/json.hpp>

#include "agents.hpp"
#include "daemon.hpp"
#include "envs.hpp"
#include "http_client.hpp"
#include "runner.hpp"

using namespace sindyrl;
using nlohmann::json;

namespace {

EmbeddedDaemon& Daemon() {
  static std::unique_ptr<EmbeddedDaemon> daemon = EmbeddedDaemon::Start(SINDYRLD_PATH);
  return *daemon;
}

RunOptions Oscillator(const std::string& agent, int steps, uint64_t seed = 2) {
  RunOptions o;
  o.env = "oscillator";
  o.agent = agent;
  o.seed = seed;
  o.steps = steps;
  o.server = Daemon().url();
  return o;
}

}  // namespace

TEST_CASE("baseline session bodies carry the run's seed", "[baselines]") {
  const auto env = MakeEnvironment("oscillator");
  const json nn = SessionBody(FindAgent("nn"), *env, 7, AgentPlannerOptions(*env, std::nullopt, 7));
  CHECK(nn["model"]["kind"] == "nn");
  CHECK(nn["model"]["nn"]["seed"] == 7);
  CHECK(nn["planner"]["seed"] == 7);
  CHECK_FALSE(nn["model"].contains("library"));
  const json dqn =
      SessionBody(FindAgent("dqn"), *env, 7, AgentPlannerOptions(*env, std::nullopt, 7));
  CHECK(dqn["agent"] == json({{"kind", "dqn"}, {"observation", "state"}, {"seed", 7}}));
  CHECK(SessionBody(FindAgent("dqn-ref"), *env, 7,
                    AgentPlannerOptions(*env, std::nullopt, 7))["agent"]["observation"] ==
        "state+reference");
  const Agent& trained = FindAgent("dqn-ref-trained");
  CHECK(trained.training_episodes == 5);
  CHECK(trained.act_options == json({{"greedy", true}}));
  // The daemon accepts each of them as they are.
  HttpClient http(Daemon().url());
  for (const char* name : {"nn", "dqn", "dqn-ref", "dqn-ref-trained"}) {
    CAPTURE(name);
    const json created = http.Post(
        "/v1/sessions",
        SessionBody(FindAgent(name), *env, 3, AgentPlannerOptions(*env, std::nullopt, 3)));
    CHECK(created["name"] == "oscillator-" + std::string(name) + "-seed3");
    http.Delete("/v1/sessions/" + created["id"].get<std::string>());
  }
}

TEST_CASE("the nn agent plans through the daemon's network", "[baselines]") {
  RunOptions o = Oscillator("nn", 40);
  o.record_models = true;
  const RunResult r = RunAgent(o);
  const auto& s = r.summary;
  CHECK(s["tracking_mse"].is_number());
  CHECK(s["final_equations"] == json::array());  // a network has none
  REQUIRE(s["model_version"].get<int>() >= 2);
  REQUIRE_FALSE(r.models.empty());
  const json& m = r.models.back()["model"];
  CHECK(m["kind"] == "nn");
  CHECK(m["coefficients"].is_null());
  CHECK(m["network"]["architecture"] == "3-64-64-2 relu, linear output");
  CHECK(r.rows()[0].model_version == 0);
  CHECK(r.rows()[39].model_version > 0);
  for (const RunRow& row : r.rows()) {
    if (row.u) CHECK(std::abs(*row.u) <= 4.0);
  }
  // Same seed, same episode through the daemon's training and planning.
  o.record_models = false;
  CHECK(TrajectoryCsv(RunAgent(o)) == TrajectoryCsv(r));
}

TEST_CASE("the dqn agents act on the grid and learn every step", "[baselines]") {
  for (const char* name : {"dqn", "dqn-ref"}) {
    CAPTURE(name);
    const RunResult r = RunAgent(Oscillator(name, 40));
    const json& a = r.summary["agent_report"];
    CHECK(a["transitions"] == 40);
    CHECK(a["gradient_steps"] == 40 - 31);  // from the 32nd transition (one minibatch) on
    CHECK(a["observation"] == (std::string(name) == "dqn" ? "state" : "state+reference"));
    CHECK(a["layers"][0] == (std::string(name) == "dqn" ? 2 : 4));
    CHECK(a["epsilon"].get<double>() == Approx(std::pow(0.995, 40)).epsilon(1e-12));
    CHECK(r.summary["model_version"] == 0);
    CHECK_FALSE(r.summary.contains("training_episodes"));
    for (const RunRow& row : r.rows()) {
      if (!row.u) continue;
      const double k = (*row.u + 4.0) / 0.8;  // 11 actions from −4 to 4
      CHECK(std::abs(k - std::round(k)) < 1e-9);
    }
  }
}

TEST_CASE("dqn-ref-trained learns from its training episodes first", "[baselines]") {
  const RunResult online = RunAgent(Oscillator("dqn-ref", 20, 4));
  const RunResult trained = RunAgent(Oscillator("dqn-ref-trained", 20, 4));
  CHECK(trained.summary["training_episodes"] == 5);
  const json& a = trained.summary["agent_report"];
  CHECK(a["transitions"] == 6 * 20);
  CHECK(a["gradient_steps"] == 6 * 20 - 31);
  // The training episodes draw from their own stream: the scored one starts where every
  // agent's episode of this seed starts.
  CHECK(trained.rows()[0].x == online.rows()[0].x);
  CHECK(trained.rows().size() == 21);
}

TEST_CASE("dqn-ref on a task without a reference is refused naming the field", "[baselines]") {
  RunOptions o;
  o.env = "pendulum";
  o.agent = "dqn-ref";
  o.steps = 5;
  o.server = Daemon().url();
  CHECK_THROWS_WITH(RunAgent(o), Catch::Contains("agent.observation state+reference"));
  CHECK(HttpClient(Daemon().url()).Get("/v1/sessions")["sessions"].empty());
}
