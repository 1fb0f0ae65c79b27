// Command-line parsing: what each command accepts, and a message naming the option otherwise.

#include <catch2/catch.hpp>

#include "cli.hpp"
#include "process.hpp"

using namespace sindyrl;

namespace {

CliCommand Parse(std::vector<std::string> args) {
  args.insert(args.begin(), "sindyrl");
  return ParseCli(args);
}

}  // namespace

TEST_CASE("cli parses simulate, run and paper", "[cli]") {
  auto sim = Parse({"simulate", "oscillator", "--actions", "a.txt", "--init", "0.5,-1e-3", "--seed",
                    "18446744073709551615"});
  CHECK(sim.kind == CliCommand::Kind::kSimulate);
  CHECK(sim.simulate.env == "oscillator");
  CHECK(sim.simulate.actions_path == "a.txt");
  REQUIRE(sim.simulate.init.has_value());
  CHECK((*sim.simulate.init)[0] == 0.5);
  CHECK((*sim.simulate.init)[1] == -1e-3);
  CHECK(sim.simulate.seed == UINT64_MAX);
  const auto cart = Parse({"simulate", "cartpole", "--actions", "a", "--init", "0,0.5,3,-1"});
  CHECK(cart.simulate.init == std::vector<double>{0.0, 0.5, 3.0, -1.0});

  auto run = Parse({"run", "pendulum", "--agent", "sindy", "--seed", "3", "--noise", "0.02",
                    "--server", "http://127.0.0.1:8080", "--out", "d", "--json", "--steps", "50",
                    "--set", "refit.window=200", "--set", "planner.kind=\"cem\""});
  CHECK(run.kind == CliCommand::Kind::kRun);
  CHECK(run.run.env == "pendulum");
  CHECK(run.run.agent == "sindy");
  CHECK(run.run.seed == 3);
  CHECK(run.run.noise == 0.02);
  CHECK(run.run.server == "http://127.0.0.1:8080");
  CHECK(run.run_out == "d");
  CHECK(run.run_json);
  CHECK(run.run.steps == 50);
  // planner.kind is --planner's (the body is built for the kind), not an override.
  REQUIRE(run.run.overrides.size() == 1);
  CHECK(run.run.overrides[0].first == "refit.window");
  CHECK(run.run.overrides[0].second == 200);
  CHECK(run.run.planner == PlannerOptions::Kind::kCem);

  CHECK(Parse({"run", "pendulum", "--agent", "sindy-offline", "--offline", "200"})
            .run.offline_transitions == 200);

  auto defaults = Parse({"run", "oscillator", "--agent", "zero"});
  CHECK_FALSE(defaults.run.noise.has_value());
  CHECK_FALSE(defaults.run.steps.has_value());
  CHECK(defaults.run.server.empty());
  CHECK(defaults.run.seed == 0);

  auto paper = Parse({"paper"});
  CHECK(paper.kind == CliCommand::Kind::kPaper);
  CHECK(paper.paper.seeds == 5);
  CHECK(paper.paper.out == "results");
  CHECK(paper.paper.jobs == 0);
  CHECK_FALSE(paper.paper.steps.has_value());
  auto quick = Parse({"paper", "--quick", "--jobs", "2", "--out", "/tmp/x"});
  CHECK(quick.paper.seeds == 1);
  CHECK(quick.paper.steps == 60);
  CHECK(quick.paper.jobs == 2);
  auto quick_more = Parse({"paper", "--quick", "--seeds", "3", "--steps", "20"});
  CHECK(quick_more.paper.seeds == 3);
  CHECK(quick_more.paper.steps == 20);

  auto help = Parse({"run", "--help"});
  CHECK(help.kind == CliCommand::Kind::kPrint);
  CHECK_THAT(help.text, Catch::Contains("--agent"));
  CHECK_THAT(Parse({"--version"}).text, Catch::Contains("sindyrl"));
}

TEST_CASE("cli usage errors name the option", "[cli]") {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{}, "subcommand"},
      {{"fly"}, "fly"},
      {{"simulate", "pendulum"}, "--actions"},
      {{"simulate", "moon", "--actions", "a"}, "unknown environment 'moon'"},
      {{"simulate", "pendulum", "--actions", "a", "--init", "1"},
       "--init: expected two numbers THETA,THETADOT, got '1'"},
      {{"simulate", "oscillator", "--actions", "a", "--init", "1"},
       "--init: expected two numbers P,V"},
      {{"simulate", "cartpole", "--actions", "a", "--init", "1,2"},
       "--init: expected four numbers X,XDOT,THETA,THETADOT, got '1,2'"},
      {{"simulate", "cartpole", "--actions", "a", "--init", "1,2,3,y"},
       "--init: fourth value 'y' is not a number"},
      {{"simulate", "pendulum", "--actions", "a", "--init", "1,2,3"}, "--init"},
      {{"simulate", "pendulum", "--actions", "a", "--init", "x,2"}, "--init: first value 'x'"},
      {{"simulate", "pendulum", "--actions", "a", "--init", "0,nan"},
       "second value 'nan' is not finite"},
      {{"simulate", "pendulum", "--actions", "a", "--seed", "-1"},
       "--seed: expected a whole number"},
      {{"simulate", "pendulum", "--actions", "a", "--seed", "99999999999999999999"}, "--seed"},
      {{"simulate", "pendulum", "--actions", "a", "--bogus"}, "--bogus"},
      {{"run", "pendulum"}, "--agent"},
      {{"run", "pendulum", "--agent", "ppo"}, "--agent: unknown agent 'ppo'"},
      {{"run", "moon", "--agent", "sindy"}, "unknown environment 'moon'"},
      {{"run", "pendulum", "--agent", "sindy", "--noise", "-0.1"}, "--noise: must be ≥ 0"},
      {{"run", "pendulum", "--agent", "sindy", "--noise", "lots"},
       "--noise: 'lots' is not a number"},
      {{"run", "pendulum", "--agent", "sindy", "--steps", "0"}, "--steps: 0 is out of range"},
      {{"run", "pendulum", "--agent", "sindy", "--steps", "1.5"},
       "--steps: expected a whole number"},
      {{"run", "pendulum", "--agent", "sindy", "--server", "localhost:8080"},
       "--server: expected http://HOST:PORT"},
      {{"run", "pendulum", "--agent", "sindy", "--server", "http://h"}, "--server"},
      {{"run", "pendulum", "--agent", "sindy", "--set", "refit.window"},
       "--set: expected PATH=JSON"},
      {{"run", "pendulum", "--agent", "sindy", "--set", "refit.window=abc"},
       "--set refit.window: the value is not JSON"},
      {{"run", "pendulum", "--agent", "sindy", "--set", "planner.kind=mpc"},
       "--set planner.kind: expected random_shooting, cem or ilqr, got 'mpc'"},
      {{"run", "pendulum", "--agent", "zero", "--set", "a=1"}, "--set: agent zero has no session"},
      {{"run", "pendulum", "--agent", "sindy", "--offline", "10"},
       "--offline: agent sindy collects no offline dataset"},
      {{"run", "pendulum", "--agent", "sindy-offline", "--offline", "0"},
       "--offline: 0 is out of range"},
      {{"paper", "--seeds", "0"}, "--seeds: 0 is out of range"},
      {{"paper", "--jobs", "many"}, "--jobs: expected a whole number"},
      {{"paper", "--server", "ftp://x:1"}, "--server"},
  };
  for (const auto& [args, message] : cases) {
    CAPTURE(args);
    CHECK_THROWS_AS(Parse(args), UsageError);
    CHECK_THROWS_WITH(Parse(args), Catch::Contains(message));
  }
}

TEST_CASE("the binary exits 2 on usage errors and prints help with 0", "[cli]") {
  auto usage = sindyrl::test::RunClient("run pendulum --agent nobody");
  CHECK(usage.code == 2);
  CHECK_THAT(usage.err, Catch::Contains("unknown agent 'nobody'"));
  CHECK(usage.out.empty());
  auto none = sindyrl::test::RunClient("");
  CHECK(none.code == 2);
  auto help = sindyrl::test::RunClient("--help");
  CHECK(help.code == 0);
  CHECK_THAT(help.out, Catch::Contains("simulate") && Catch::Contains("paper"));
}

TEST_CASE("help names the token and --server only where they apply", "[cli]") {
  const std::string simulate = Parse({"simulate", "--help"}).text;
  CHECK_THAT(simulate, !Catch::Contains("SINDYRL_TOKEN") && !Catch::Contains("--server"));
  for (const char* command : {"run", "paper", "sessions"}) {
    CAPTURE(command);
    CHECK_THAT(Parse({command, "--help"}).text,
               Catch::Contains("SINDYRL_TOKEN") && Catch::Contains("--server"));
  }
  CHECK_THAT(Parse({"--help"}).text, Catch::Contains("SINDYRL_TOKEN"));
}

TEST_CASE("help shows each option's kind of value, not TEXT for numbers", "[cli]") {
  // option → the value name its help line shows.
  const std::vector<std::tuple<std::string, std::string, std::string>> cases = {
      {"simulate", "--seed", "UINT"}, {"simulate", "--init", "A,B,..."},
      {"run", "--seed", "UINT"},      {"run", "--noise", "SIGMA"},
      {"run", "--steps", "N"},        {"run", "--offline", "N"},
      {"run", "--server", "URL"},     {"run", "--out", "DIR"},
      {"run", "--set", "PATH=JSON"},  {"run", "--agent", "AGENT"},
      {"paper", "--seeds", "N"},      {"paper", "--jobs", "N"},
      {"paper", "--steps", "N"},      {"paper", "--server", "URL"},
      {"paper", "--out", "DIR"},
  };
  for (const auto& [command, option, value] : cases) {
    CAPTURE(command, option);
    const std::string help = Parse({command, "--help"}).text;
    const size_t at = help.find("  " + option + " ");
    REQUIRE(at != std::string::npos);
    const std::string line = help.substr(at, help.find('\n', at) - at);
    CHECK_THAT(line, Catch::Contains(option + " " + value));
    CHECK_THAT(line, !Catch::Contains("TEXT"));
  }
}
