// Several episodes in one session (`run --episodes N`): episode 1 is the single-episode run,
// the model and the buffer carry over, every agent supports it, and the files per episode.

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "agents.hpp"
#include "cli.hpp"
#include "daemon.hpp"
#include "http_client.hpp"
#include "process.hpp"
#include "runner.hpp"

using namespace sindyrl;
using nlohmann::json;
using sindyrl::test::ReadText;
using sindyrl::test::RunClient;
using sindyrl::test::TempDir;

namespace {

EmbeddedDaemon& Daemon() {
  static std::unique_ptr<EmbeddedDaemon> daemon = EmbeddedDaemon::Start(SINDYRLD_PATH);
  return *daemon;
}

RunOptions Options(const std::string& env, const std::string& agent, int steps, int episodes,
                   uint64_t seed = 3) {
  RunOptions o;
  o.env = env;
  o.agent = agent;
  o.seed = seed;
  o.steps = steps;
  o.episodes = episodes;
  o.server = Daemon().url();
  return o;
}

}  // namespace

TEST_CASE("episode 1 of a multi-episode run is the one-episode run, bit for bit", "[episodes]") {
  for (const auto& [env, agent] :
       std::vector<std::pair<std::string, std::string>>{{"oscillator", "sindy"},
                                                        {"gym-pendulum", "sindy"},
                                                        {"cartpole", "oracle"},
                                                        {"pendulum", "nn"}}) {
    CAPTURE(env, agent);
    const int steps = agent == "oracle" ? 15 : 60;
    const RunResult one = RunAgent(Options(env, agent, steps, 1));
    const RunResult three = RunAgent(Options(env, agent, steps, 3));
    REQUIRE(three.episodes.size() == 3);
    CHECK(TrajectoryCsv(three, 0) == TrajectoryCsv(one));
    CHECK_FALSE(one.summary.contains("episodes"));
    // Each episode starts from its own draw.
    CHECK(three.episodes[1].rows[0].x != three.episodes[0].rows[0].x);
    CHECK(three.episodes[2].rows[0].x != three.episodes[1].rows[0].x);
    // The summary's keys are the last episode's; "episodes" lists all three.
    const json& list = three.summary["episodes"];
    REQUIRE(list.size() == 3);
    for (int e = 0; e < 3; ++e) {
      CHECK(list[e]["episode"] == e + 1);
      CHECK(list[e]["env_steps"] == steps * (e + 1));
      CHECK(list[e]["wall_seconds"].get<double>() >= 0);
    }
    const json metrics = list[2];
    for (const auto& [k, v] : metrics.items()) {
      if (k == "episode" || k == "env_steps" || k == "wall_seconds") continue;
      CAPTURE(k);
      CHECK(three.summary[k] == v);
    }
  }
}

TEST_CASE("the model and the buffer carry over from episode to episode", "[episodes]") {
  const RunResult r = RunAgent(Options("oscillator", "sindy", 40, 3));
  const auto& eps = r.episodes;
  // Refits every 10 once 10 are stored: episode 2 starts with the model episode 1 left.
  CHECK(eps[0].rows.front().model_version == 0);
  CHECK(eps[1].rows.front().model_version == eps[0].rows.back().model_version);
  CHECK(eps[1].rows.front().model_version > 0);
  CHECK(eps[2].summary["model_version"].get<int>() > eps[1].summary["model_version"].get<int>());
  // Every action came from the daemon's planner once the first episode had fitted.
  for (const RunRow& row : eps[2].rows) {
    if (row.u) CHECK(std::abs(*row.u) <= 4.0);
  }
}

TEST_CASE("every agent runs several episodes in one session", "[episodes]") {
  for (const Agent& agent : Agents()) {
    CAPTURE(agent.name);
    const RunResult r = RunAgent(Options("oscillator", agent.name, 20, 2));
    REQUIRE(r.episodes.size() == 2);
    const json& list = r.summary["episodes"];
    REQUIRE(list.size() == 2);
    // env_steps counts everything the agent learned from: the offline dataset and the
    // training episodes too.
    const int64_t before =
        (agent.offline ? 100 : 0) + static_cast<int64_t>(agent.training_episodes) * 20;
    CHECK(list[0]["env_steps"] == before + 20);
    CHECK(list[1]["env_steps"] == before + 40);
    CHECK(list[1]["tracking_mse"].is_number());
  }
  CHECK(HttpClient(Daemon().url()).Get("/v1/sessions")["sessions"].empty());
}

TEST_CASE("the DQN keeps learning across episodes", "[episodes]") {
  const RunResult r = RunAgent(Options("oscillator", "dqn", 40, 3));
  const json& a = r.summary["agent_report"];
  CHECK(a["transitions"] == 3 * 40);
  CHECK(a["gradient_steps"] == 3 * 40 - 31);
  CHECK(a["epsilon"].get<double>() == Approx(std::pow(0.995, 3 * 40)).epsilon(1e-12));
}

TEST_CASE("run --episodes writes a trajectory per episode and lists them", "[episodes][cli]") {
  TempDir dir;
  const auto out = dir.path() / "run";
  auto r = RunClient("run gym-pendulum --agent zero --episodes 3 --steps 10 --json --out '" +
                     out.string() + "'");
  REQUIRE(r.code == 0);
  const json s = json::parse(r.out);
  REQUIRE(s["episodes"].size() == 3);
  CHECK(s["episodes"][2]["env_steps"] == 30);
  CHECK(s["return"] == s["episodes"][2]["return"]);
  // trajectory.csv is the last episode's, as the summary's top-level keys are.
  CHECK(ReadText(out / "trajectory.csv") == ReadText(out / "trajectory_ep3.csv"));
  for (int e = 1; e <= 3; ++e) {
    const std::string csv = ReadText(out / ("trajectory_ep" + std::to_string(e) + ".csv"));
    CHECK(std::count(csv.begin(), csv.end(), '\n') == 12);  // header, 10 steps, final state
  }
  CHECK(json::parse(ReadText(out / "summary.json")) == s);
}

TEST_CASE("run parses episodes and planner options", "[episodes][cli]") {
  auto parse = [](std::vector<std::string> args) {
    args.insert(args.begin(), "sindyrl");
    return ParseCli(args);
  };
  const CliCommand c =
      parse({"run", "cartpole", "--agent", "sindy", "--episodes", "4", "--planner", "cem"});
  CHECK(c.run.episodes == 4);
  CHECK(c.run.planner == PlannerOptions::Kind::kCem);
  CHECK(
      parse({"run", "cartpole", "--agent", "oracle", "--planner", "random_shooting"}).run.planner ==
      PlannerOptions::Kind::kRandomShooting);
  CHECK(parse({"run", "cartpole", "--agent", "sindy"}).run.episodes == 1);
  // --set planner.kind is --planner, for the oracle too (it has no session to --set).
  for (const char* agent : {"sindy", "oracle"}) {
    CAPTURE(agent);
    const CliCommand set =
        parse({"run", "pendulum", "--agent", agent, "--set", "planner.kind=\"ilqr\""});
    CHECK(set.run.planner == PlannerOptions::Kind::kIlqr);
    CHECK(set.run.overrides.empty());
  }
  CHECK(parse({"run", "pendulum", "--agent", "sindy", "--planner", "ilqr"}).run.planner ==
        PlannerOptions::Kind::kIlqr);
  for (const auto& [args, message] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"run", "cartpole", "--agent", "sindy", "--episodes", "0"},
            "--episodes: 0 is out of range"},
           {{"run", "cartpole", "--agent", "sindy", "--planner", "mppi"},
            "--planner: expected random_shooting, cem or ilqr, got 'mppi'"},
           {{"run", "pendulum", "--agent", "sindy", "--planner", "cem", "--set",
             "planner.kind=\"ilqr\""},
            "--set planner.kind=ilqr contradicts --planner cem"},
           {{"run", "oscillator", "--agent", "dqn", "--planner", "cem"},
            "--planner: agent dqn does not plan"},
           {{"run", "oscillator", "--agent", "zero", "--planner", "cem"},
            "--planner: agent zero does not plan"}}) {
    CAPTURE(args);
    CHECK_THROWS_WITH(parse(args), Catch::Contains(message));
  }
}

TEST_CASE("each environment's planner reaches the session and the oracle", "[episodes]") {
  const auto cart = MakeEnvironment("cartpole");
  const PlannerOptions cem = AgentPlannerOptions(*cart, std::nullopt, 9);
  CHECK(cem.kind == PlannerOptions::Kind::kCem);
  CHECK(cem.seed == 9);
  const json body = SessionBody(FindAgent("sindy"), *cart, 9, cem);
  CHECK(body["planner"]["kind"] == "cem");
  CHECK(body["planner"]["population"] == cart->defaults().cem.population);
  CHECK(body["planner"]["iterations"] == cart->defaults().cem.cem.iterations);
  CHECK(body["planner"]["seed"] == 9);
  const json rs = SessionBody(FindAgent("sindy"), *cart, 9,
                              AgentPlannerOptions(*cart, PlannerOptions::Kind::kRandomShooting, 9));
  CHECK(rs["planner"] == json({{"kind", "random_shooting"},
                               {"horizon", cart->defaults().random_shooting.horizon},
                               {"population", cart->defaults().random_shooting.population},
                               {"seed", 9}}));
  // The study's environments keep random shooting.
  for (const char* name : {"pendulum", "oscillator"}) {
    CHECK(AgentPlannerOptions(*MakeEnvironment(name), std::nullopt, 0).kind ==
          PlannerOptions::Kind::kRandomShooting);
  }
  // iLQR: the measured settings where there are some, else CEM's horizon and the defaults.
  REQUIRE(cart->defaults().ilqr);
  const json il = SessionBody(FindAgent("sindy"), *cart, 9,
                              AgentPlannerOptions(*cart, PlannerOptions::Kind::kIlqr, 9));
  CHECK(il["planner"]["kind"] == "ilqr");
  CHECK(il["planner"]["horizon"] == cart->defaults().ilqr->horizon);
  CHECK(il["planner"]["ilqr"]["iterations"] == cart->defaults().ilqr->ilqr.iterations);
  CHECK(il["planner"]["ilqr"]["init"] == "zero");
  CHECK(il["planner"]["seed"] == 9);
  CHECK_FALSE(il["planner"].contains("iterations"));
  const auto osc = MakeEnvironment("oscillator");
  REQUIRE_FALSE(osc->defaults().ilqr);
  const PlannerOptions fallback = AgentPlannerOptions(*osc, PlannerOptions::Kind::kIlqr, 9);
  CHECK(fallback.kind == PlannerOptions::Kind::kIlqr);
  CHECK(fallback.horizon == osc->defaults().cem.horizon);
  CHECK(fallback.ilqr.iterations == 2);
  // The daemon accepts the bodies as they are.
  HttpClient http(Daemon().url());
  for (const json& b : {body, rs, il}) {
    const json created = http.Post("/v1/sessions", b);
    CHECK(created["planner"]["kind"] == b["planner"]["kind"]);
    http.Delete("/v1/sessions/" + created["id"].get<std::string>());
  }
}

TEST_CASE("cart-double-pendulum runs with the oracle and with a fitted SINDy model",
          "[episodes][cart-double-pendulum]") {
  // The oracle plans with the true dynamics client side (CEM 500 × 30, 5 iterations).
  const RunResult oracle = RunAgent(Options("cart-double-pendulum", "oracle", 5, 1));
  REQUIRE(oracle.episodes.size() == 1);
  CHECK(oracle.summary["steps"] == 5);
  CHECK(oracle.summary["pilco_cost"].is_number());
  CHECK(oracle.summary["success"] == false);
  for (const RunRow& row : oracle.episodes[0].rows) {
    if (row.u) CHECK(std::abs(*row.u) <= 20.0);
  }
  // The daemon takes the session (two angle pairs, seven cost terms) and fits the library after
  // the environment's 100 exploration steps; the first planned action follows.
  const RunResult sindy = RunAgent(Options("cart-double-pendulum", "sindy", 102, 1));
  CHECK(sindy.summary["model_version"].get<int>() >= 1);
  CHECK(sindy.episodes[0].rows.back().model_version >= 1);
}

TEST_CASE("run --episodes prints totals that say so and a line per episode", "[episodes][cli]") {
  auto r = RunClient("run gym-pendulum --agent zero --episodes 3 --steps 10");
  REQUIRE(r.code == 0);
  INFO(r.out);
  CHECK_THAT(r.out, Catch::StartsWith("gym-pendulum / zero / seed 0: 3 episodes of 10 steps in "));
  CHECK_THAT(r.out, Catch::Contains(" s in total\n"));
  for (int e = 1; e <= 3; ++e) {
    CHECK_THAT(r.out, Catch::Contains("  episode " + std::to_string(e) + ": return "));
  }
  CHECK_THAT(r.out, Catch::Contains(" s, env_steps 30, model_version 0\n"));
  auto one = RunClient("run gym-pendulum --agent zero --steps 10");
  REQUIRE(one.code == 0);
  CHECK_THAT(one.out, Catch::StartsWith("gym-pendulum / zero / seed 0: 10 steps in "));
  CHECK_THAT(one.out, !Catch::Contains("episode"));
  auto help = RunClient("run --help");
  CHECK_THAT(help.out, !Catch::Contains("one closed-loop episode"));
  CHECK_THAT(help.out, Catch::Contains("--episodes N"));
}

TEST_CASE("run --pace holds each episode to steps·dt/FACTOR on the steady clock",
          "[episodes][cli]") {
  // A lower bound only: a paced run cannot be faster than its deadlines on any machine, and
  // the zero agent's 10 steps take microseconds unpaced.
  const double dt = MakeEnvironment("oscillator")->dt();
  RunOptions o;
  o.env = "oscillator";
  o.agent = "zero";
  o.steps = 10;
  o.episodes = 2;
  o.pace = 2.0;
  const auto start = std::chrono::steady_clock::now();
  const RunResult r = RunAgent(o);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  CHECK(elapsed >= 2 * 10 * dt / 2.0);
  for (const EpisodeResult& e : r.episodes) {
    CHECK(e.summary["wall_seconds"].get<double>() >= 10 * dt / 2.0);
  }
  // The command line: the option reaches the run, bad factors are refused naming it.
  auto cli = RunClient("run oscillator --agent zero --steps 10 --pace 1 --json");
  REQUIRE(cli.code == 0);
  CHECK(json::parse(cli.out)["wall_seconds"].get<double>() >= 10 * dt);
  auto parse = [](std::vector<std::string> args) {
    args.insert(args.begin(), "sindyrl");
    return ParseCli(args);
  };
  CHECK(parse({"run", "oscillator", "--agent", "zero"}).run.pace == 0.0);
  CHECK(parse({"run", "oscillator", "--agent", "zero", "--pace", "0.5"}).run.pace == 0.5);
  CHECK_THROWS_WITH(parse({"run", "oscillator", "--agent", "zero", "--pace", "-1"}),
                    Catch::Contains("--pace: must be ≥ 0, got -1"));
  CHECK_THROWS_WITH(parse({"run", "oscillator", "--agent", "zero", "--pace", "fast"}),
                    Catch::Contains("--pace: "));
  o.pace = std::nan("");
  CHECK_THROWS_WITH(RunAgent(o), Catch::Contains("--pace"));
}
