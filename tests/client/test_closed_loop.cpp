// Closed-loop episodes through a real sindyrld on loopback, the embedded daemon's lifecycle,
// and a one-seed, short-episode `paper`.

#include <signal.h>

#include <catch2/catch.hpp>
#include <cerrno>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "daemon.hpp"
#include "http_client.hpp"
#include "paper/lqr_balance.hpp"
#include "paper/paper.hpp"
#include "process.hpp"
#include "runner.hpp"

using namespace sindyrl;
using nlohmann::json;
using sindyrl::test::ReadText;
using sindyrl::test::RunClient;
using sindyrl::test::TempDir;

namespace {

// One daemon for the in-process tests of this file.
EmbeddedDaemon& Daemon() {
  static std::unique_ptr<EmbeddedDaemon> daemon = EmbeddedDaemon::Start(SINDYRLD_PATH);
  return *daemon;
}

int CountLines(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

}  // namespace

TEST_CASE("embedded daemon starts on an ephemeral port and stops on SIGTERM", "[closed_loop]") {
  auto daemon = EmbeddedDaemon::Start(SINDYRLD_PATH);
  const pid_t pid = daemon->pid();
  CHECK(daemon->port() > 0);
  HttpClient http(daemon->url());
  CHECK(http.Get("/healthz")["status"] == "ok");
  CHECK(::kill(pid, 0) == 0);
  const int status = daemon->Stop();
  CHECK(WIFEXITED(status));
  CHECK(::kill(pid, 0) == -1);
  CHECK(errno == ESRCH);
  CHECK_THROWS_AS(http.Get("/healthz"), ApiError);

  CHECK_THROWS_WITH(EmbeddedDaemon::Start("/bin/false"),
                    Catch::Contains("before it wrote its port file"));
}

TEST_CASE("online SINDy-RL closes the loop on the oscillator", "[closed_loop]") {
  RunOptions o;
  o.env = "oscillator";
  o.agent = "sindy";
  o.seed = 3;
  o.steps = 80;
  o.server = Daemon().url();
  o.record_models = true;
  int last_progress = 0;
  o.progress = [&](int done, int total) {
    CHECK(total == 80);
    last_progress = done;
  };
  const RunResult r = RunAgent(o);
  CHECK(last_progress == 80);
  REQUIRE(r.rows().size() == 81);
  const auto& s = r.summary;
  CHECK(s["env"] == "oscillator");
  CHECK(s["agent"] == "sindy");
  CHECK(s["seed"] == 3);
  CHECK(s["steps"] == 80);
  CHECK(s["tracking_mse"].is_number());
  CHECK(s["model_version"].get<int>() >= 5);  // refits every 10 steps once 10 are stored
  REQUIRE(s["final_equations"].size() == 2);
  CHECK_THAT(s["final_equations"][1].get<std::string>(), Catch::StartsWith("(v)' = "));
  CHECK(r.models.size() == s["model_version"].get<size_t>());
  CHECK(r.model_history["models"].is_array());
  // Once planning, every action is within bounds and the true states follow the simulator.
  for (const RunRow& row : r.rows()) {
    if (row.u) CHECK(std::abs(*row.u) <= 4.0);
  }
  CHECK(r.rows()[0].model_version == 0);
  CHECK(r.rows()[79].model_version > 0);

  // The same seed gives the same episode, bit for bit.
  o.progress = nullptr;
  const RunResult again = RunAgent(o);
  CHECK(TrajectoryCsv(again) == TrajectoryCsv(r));
}

TEST_CASE("the pendulum agent sees noisy observations of the true state", "[closed_loop]") {
  RunOptions o;
  o.env = "pendulum";
  o.agent = "sindy";
  o.seed = 1;
  o.steps = 60;
  o.server = Daemon().url();
  const RunResult r = RunAgent(o);
  CHECK(r.summary["noise"] == 0.01);
  CHECK(r.summary.contains("success"));
  CHECK(r.summary.contains("upright_from_step"));
  double sum = 0;
  int n = 0;
  for (const RunRow& row : r.rows()) {
    const double e = row.obs(2) - row.x(1);
    sum += e * e;
    ++n;
  }
  CHECK(std::sqrt(sum / n) == Approx(0.01).epsilon(0.3));
  CHECK(r.observation_names == std::vector<std::string>{"cos_th", "sin_th", "thdot"});
}

TEST_CASE("oracle and zero agents run client side, offline SINDy fits once", "[closed_loop]") {
  RunOptions o;
  o.env = "oscillator";
  o.steps = 200;
  o.agent = "zero";
  const double zero = RunAgent(o).summary["tracking_mse"].get<double>();
  o.agent = "oracle";
  const double oracle = RunAgent(o).summary["tracking_mse"].get<double>();
  CHECK(oracle < 0.2 * zero);  // the true model tracks; doing nothing does not

  RunOptions off;
  off.env = "pendulum";
  off.agent = "sindy-offline";
  off.noise = 0.0;
  off.steps = 40;
  off.server = Daemon().url();
  const RunResult r = RunAgent(off);
  CHECK(r.summary["model_version"] == 1);  // refit.every = 0: the one offline fit
  CHECK(r.summary["final_equations"].size() == 3);
  for (const RunRow& row : r.rows()) CHECK(row.model_version == 1);
}

TEST_CASE("the oracle's iLQR swings the cart-double-pendulum up and holds it", "[closed_loop]") {
  // The environment's iLQR settings: horizon 40, one iteration per act, RK4 rollouts, the
  // previous plan as a policy. With the open-loop shift the same planner never holds it.
  RunOptions o;
  o.env = "cart-double-pendulum";
  o.agent = "oracle";
  o.planner = PlannerOptions::Kind::kIlqr;
  o.seed = GENERATE(0, 3);
  CAPTURE(o.seed);
  const RunResult r = RunAgent(o);
  INFO(r.summary.dump());
  CHECK(r.summary["success"] == true);
  CHECK(r.summary["upright_from_step"].get<int>() < 100);
}

TEST_CASE("an LQR gain from a SINDy cart-pole model holds the true cart-pole from 0.2 rad",
          "[closed_loop]") {
  const uint64_t seed = GENERATE(0, 1, 2, 3, 4);
  const LqrBalance r = RunLqrBalance(Daemon().url(), seed);
  INFO(LqrBalanceJson(r).dump());
  REQUIRE(r.error.empty());
  CHECK(r.model_version == 1);
  REQUIRE(r.gain.size() == 5);
  CHECK(r.spectral_radius < 1.0);
  CHECK(r.success);
  CHECK(r.max_error < 0.05);
}

TEST_CASE("a daemon's refusal surfaces with its field, and no session is left", "[closed_loop]") {
  RunOptions o;
  o.env = "oscillator";
  o.agent = "sindy";
  o.steps = 5;
  o.server = Daemon().url();
  o.overrides = {{"refit.window", "many"}};
  CHECK_THROWS_WITH(RunAgent(o), Catch::Contains("refit.window"));
  HttpClient http(Daemon().url());
  const json before = http.Get("/v1/sessions");
  o.overrides.clear();
  RunAgent(o);
  CHECK(http.Get("/v1/sessions")["sessions"].size() == before["sessions"].size());

  o.server = "http://127.0.0.1:1";
  CHECK_THROWS_WITH(RunAgent(o), Catch::Contains("cannot connect"));
}

TEST_CASE("cannot connect names the URL and the reason", "[closed_loop][cli]") {
  // Port 1 on loopback: nothing listens, so the kernel refuses at once.
  HttpClient http("http://127.0.0.1:1/");
  CHECK_THROWS_WITH(http.Get("/healthz"),
                    Catch::Contains("GET /healthz: cannot connect to http://127.0.0.1:1: ") &&
                        Catch::Contains("Connection refused"));
  auto r = RunClient("run oscillator --agent sindy --steps 5 --server http://127.0.0.1:1");
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Catch::Contains("cannot connect to http://127.0.0.1:1: Connection refused"));
}

TEST_CASE("sindyrl run with the embedded daemon writes its files and a JSON line",
          "[closed_loop][cli]") {
  TempDir dir;
  const auto out = dir.path() / "run";
  auto r = RunClient("run oscillator --agent sindy --steps 40 --seed 2 --json --out '" +
                     out.string() + "'");
  REQUIRE(r.code == 0);
  const std::string last = r.out.substr(r.out.rfind('\n', r.out.size() - 2) + 1);
  const json s = json::parse(last);
  CHECK(s["env"] == "oscillator");
  CHECK(s["steps"] == 40);
  CHECK(s["wall_seconds"].get<double>() > 0);
  const std::string csv = ReadText(out / "trajectory.csv");
  CHECK(csv.rfind("t,p,v,obs_p,obs_v,u,cost,model_version\n", 0) == 0);
  CHECK(CountLines(csv) == 42);
  CHECK(json::parse(ReadText(out / "model_history.json"))["models"].size() >= 1);
  CHECK(json::parse(ReadText(out / "summary.json")) == s);

  // An error from the daemon: exit 1, the field named; the embedded daemon is stopped.
  auto bad = RunClient("run oscillator --agent sindy --steps 5 --set model.kind='\"tree\"'");
  CHECK(bad.code == 1);
  CHECK_THAT(bad.err, Catch::Contains("model.kind"));
}

TEST_CASE("sindyrl paper --quick writes results, report and figures", "[closed_loop][cli]") {
  TempDir dir;
  const auto out = dir.path() / "results";
  auto r = RunClient("paper --quick --steps 20 --jobs 2 --out '" + out.string() + "'");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("report: " + (out / "report.md").string()));
  const json results = json::parse(ReadText(out / "results.json"));
  CHECK(results["seeds"] == 1);
  CHECK(results["steps"] == 20);
  CHECK_FALSE(results.contains("only"));
  REQUIRE(results["experiments"].size() == Experiments().size());
  for (size_t i = 0; i < Experiments().size(); ++i) {
    const json& e = results["experiments"][i];
    const Experiment& x = Experiments()[i];
    CAPTURE(x.id);
    CHECK(e["id"] == x.id);
    REQUIRE(e["runs"].size() == 1);
    CHECK_FALSE(e["runs"][0].contains("error"));
    const auto dir_of = out / e["runs"][0]["dir"].get<std::string>();
    CHECK(std::filesystem::exists(dir_of / "trajectory.csv"));
    if (x.episodes == 1) {
      CHECK_FALSE(std::filesystem::exists(dir_of / "trajectory_ep1.csv"));
      CHECK_FALSE(e.contains("episodes"));
    } else {
      CHECK(e["episodes"] == x.episodes);
      CHECK(e["runs"][0]["episodes"].size() == static_cast<size_t>(x.episodes));
      CHECK(e["aggregate"]["per_episode"].size() == static_cast<size_t>(x.episodes));
      CHECK(std::filesystem::exists(dir_of /
                                    ("trajectory_ep" + std::to_string(x.episodes) + ".csv")));
    }
    CHECK(e["aggregate"]["cost"]["env_steps"].get<int>() >= 20 * x.episodes);
  }
  const std::string report = ReadText(out / "report.md");
  CHECK_THAT(report, Catch::Contains("Table 1") && Catch::Contains("0.18") &&
                         Catch::Contains("0.17") && Catch::Contains("11.15") &&
                         Catch::Contains("Pendulum swing-up"));
  // The baselines: trained-on column, and what their learners did.
  CHECK_THAT(report, Catch::Contains("`oscillator-nn`") &&
                         Catch::Contains("`oscillator-dqn-ref-trained`") &&
                         Catch::Contains("120 (100 before the scored episode)") &&
                         Catch::Contains("Baselines: what the learners did") &&
                         Catch::Contains("3-64-64-2 relu, linear output") &&
                         Catch::Contains("4-64-64-11 relu, linear output"));
  // Beyond the study: the learning curves with their anchors, the cart-pole, the costs.
  CHECK_THAT(report, Catch::Contains("## Beyond the study") &&
                         Catch::Contains("SAC -157 ± 89 and TD3 -152 ± 90 after 20,000") &&
                         Catch::Contains("rl-baselines3-zoo") &&
                         Catch::Contains("### Cart-pole swing-up") &&
                         Catch::Contains("## What each experiment cost") &&
                         Catch::Contains("| `cartpole-sindy` | 1 | 60 |"));
  for (const char* fig :
       {"fig3_parameters.png", "fig5_pendulum_online.png", "fig6_pendulum_offline.png",
        "fig7_oscillator_tracking.png", "fig8_pendulum_v1_learning.png", "fig9_cartpole.png"}) {
    CAPTURE(fig);
    CHECK(std::filesystem::file_size(out / "figures" / fig) > 1000);
    CHECK_THAT(report, Catch::Contains(std::string("figures/") + fig));
  }
}

TEST_CASE("sindyrl paper --only runs a subset", "[closed_loop][cli]") {
  TempDir dir;
  const auto out = dir.path() / "results";
  auto r = RunClient(
      "paper --seeds 2 --steps 15 --jobs 2 --only 'cartpole-*' gym-pendulum-dqn "
      "--out '" +
      out.string() + "'");
  INFO(r.err);
  REQUIRE(r.code == 0);
  const json results = json::parse(ReadText(out / "results.json"));
  CHECK(results["only"] == json({"cartpole-*", "gym-pendulum-dqn"}));
  std::vector<std::string> ids;
  for (const json& e : results["experiments"]) {
    ids.push_back(e["id"]);
    CHECK(e["runs"].size() == 2);
  }
  // In the table's order, whatever the order on the command line.
  CHECK(ids == std::vector<std::string>{
                   "gym-pendulum-dqn", "cartpole-sindy", "cartpole-sindy-midpoint",
                   "cartpole-ensemble", "cartpole-oracle", "cartpole-zero", "cartpole-sindy-ilqr",
                   "cartpole-oracle-ilqr", "cartpole-sindy-mass-matrix", "cartpole-dyna"});
  CHECK_FALSE(std::filesystem::exists(out / "runs" / "oscillator-sindy-seed0"));
  const std::string report = ReadText(out / "report.md");
  CHECK_THAT(report, Catch::Contains("--only cartpole-* gym-pendulum-dqn") &&
                         Catch::Contains("## Beyond the study") && !Catch::Contains("Table 1") &&
                         Catch::Contains("## Gradient-based planning") &&
                         Catch::Contains("### LQR balance of the cart-pole") &&
                         !Catch::Contains("## Pendulum swing-up"));

  auto parse = [](std::vector<std::string> args) {
    args.insert(args.begin(), "sindyrl");
    return ParseCli(args);
  };
  CHECK(parse({"paper", "--only", "oscillator-sindy", "cartpole-*"}).paper.only ==
        std::vector<std::string>{"oscillator-sindy", "cartpole-*"});
  CHECK_THROWS_WITH(parse({"paper", "--only", "moon"}),
                    Catch::Contains("--only: no experiment 'moon'") &&
                        Catch::Contains("oscillator-sindy") && Catch::Contains("cartpole-zero"));
  CHECK_THROWS_WITH(parse({"paper", "--only", "x*"}), Catch::Contains("no experiment 'x*'"));
}
