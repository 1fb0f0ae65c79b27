#include "cli.hpp"

#include <CLI/CLI.hpp>
#include <cctype>
#include <cmath>
#include <csignal>
#include <iostream>
#include <memory>
#include <sstream>

#include "agents.hpp"
#include "daemon.hpp"
#include "envs.hpp"
#include "http_client.hpp"
#include "progress.hpp"

namespace sindyrl {

namespace {

uint64_t ParseUnsigned(const std::string& text, const std::string& field, uint64_t min,
                       uint64_t max) {
  uint64_t v = 0;
  bool ok = !text.empty() && text.size() <= 20;
  for (char c : text) {
    if (c < '0' || c > '9') {
      ok = false;
      break;
    }
    const uint64_t d = static_cast<uint64_t>(c - '0');
    if (v > (UINT64_MAX - d) / 10) {
      ok = false;
      break;
    }
    v = v * 10 + d;
  }
  if (!ok) {
    throw UsageError(field + ": expected a whole number, got '" + text + "'");
  }
  if (v < min || v > max) {
    throw UsageError(field + ": " + text + " is out of range [" + std::to_string(min) + ", " +
                     std::to_string(max) + "]");
  }
  return v;
}

void CheckEnv(const std::string& env) {
  try {
    MakeEnvironment(env);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("ENV: ") + e.what());
  }
}

void CheckServer(const std::string& url) {
  try {
    CheckServerUrl(url);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

constexpr uint64_t kMaxSteps = 1000000;

// The commands that talk to a daemon say how they authenticate; simulate does not.
std::string TokenFooter(const std::string& scope) {
  return "Environment" + scope +
         ": SINDYRL_TOKEN, when set, is sent as 'Authorization: Bearer ...' to --server "
         "(daemons started with --tokens).";
}

}  // namespace

namespace {

// "a, b or c".
std::string OneOf(const std::vector<std::string>& names) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    out += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  }
  return out;
}

// The planner kinds' table's names.
std::string PlannerNames() { return PlannerKindList(); }

// The options as typed, checked once the parse is done.
struct RawOptions {
  std::string env, seed = "0", init, noise, steps, seeds = "5", jobs = "0";
  std::string episodes, planner, pace, offline;
  std::vector<std::string> sets;
  bool quick = false;
};

CLI::App* AddSimulate(CLI::App* app, RawOptions* raw, CliCommand* cmd) {
  auto* sim = app->add_subcommand("simulate", "open-loop run of the true simulator, CSV on stdout");
  sim->add_option("ENV", raw->env, OneOf(EnvironmentNames()))->required()->type_name("ENV");
  sim->add_option("--actions", cmd->simulate.actions_path, "one action per line ('-': stdin)")
      ->required()
      ->type_name("FILE");
  sim->add_option("--init", raw->init,
                  "initial true state: THETA,THETADOT, P,V, X,XDOT,THETA,THETADOT (cartpole) or "
                  "X,XDOT,THETA1,THETA2,THETA1DOT,THETA2DOT (cart-double-pendulum); default: the "
                  "seeded draw")
      ->type_name("A,B,...");
  sim->add_option("--seed", raw->seed, "seed of the initial draw (default 0)")->type_name("UINT");
  return sim;
}

CLI::App* AddRun(CLI::App* app, RawOptions* raw, CliCommand* cmd) {
  auto* run = app->add_subcommand(
      "run", "closed-loop episodes against sindyrld (one, or --episodes N in one session)");
  run->add_option("ENV", raw->env, OneOf(EnvironmentNames()))->required()->type_name("ENV");
  std::string agents_help;
  for (const Agent& a : Agents()) agents_help += (agents_help.empty() ? "" : ", ") + a.name;
  run->add_option("--agent", cmd->run.agent, agents_help)->required()->type_name("AGENT");
  run->add_option("--seed", raw->seed, "seed of the episode and the planner (default 0)")
      ->type_name("UINT");
  run->add_option("--noise", raw->noise, "observation noise σ (default: pendulum 0.01, others 0)")
      ->type_name("SIGMA");
  run->add_option("--server", cmd->run.server, "http://HOST:PORT; default: an embedded sindyrld")
      ->type_name("URL");
  run->add_option("--out", cmd->run_out,
                  "write trajectory.csv (the last episode; trajectory_epE.csv per episode when "
                  "several), "
                  "summary.json, model_history.json")
      ->type_name("DIR");
  run->add_flag("--json", cmd->run_json,
                "print a one-line JSON summary last (several episodes: the last one's metrics, "
                "each under \"episodes\", wall_seconds of the whole run)");
  run->add_option("--steps", raw->steps, "episode length (default: the environment's)")
      ->type_name("N");
  run->add_option("--episodes", raw->episodes,
                  "episodes in one session, the model carried over (default 1)")
      ->type_name("N");
  run->add_option("--pace", raw->pace,
                  "real-time factor: 1 steps at the environment's dt (a controller on hardware "
                  "would), 10 ten times faster; 0 as fast as possible (default)")
      ->type_name("FACTOR");
  run->add_option("--planner", raw->planner,
                  PlannerNames() +
                      ", with the environment's settings for it (default: the environment's "
                      "choice)")
      ->type_name("KIND");
  run->add_option("--offline", raw->offline,
                  "sindy-offline: transitions in the offline dataset (default: the env's)")
      ->type_name("N");
  run->add_option("--set", raw->sets,
                  "override a session field, e.g. refit.window=200 (repeatable)")
      ->type_name("PATH=JSON");
  run->footer(TokenFooter(""));
  return run;
}

CLI::App* AddPaper(CLI::App* app, RawOptions* raw, CliCommand* cmd) {
  auto* paper = app->add_subcommand("paper", "every experiment of the study, report and figures");
  paper->add_option("--seeds", raw->seeds, "seeds per experiment (default 5)")->type_name("N");
  paper->add_option("--out", cmd->paper.out, "output directory (default results/)")
      ->type_name("DIR");
  paper
      ->add_option("--server", cmd->paper.server, "http://HOST:PORT; default: an embedded sindyrld")
      ->type_name("URL");
  paper->add_option("--jobs", raw->jobs, "runs at a time (default: number of cores)")
      ->type_name("N");
  paper->add_option("--steps", raw->steps, "shorter episodes (smoke test)")->type_name("N");
  paper
      ->add_option("--only", cmd->paper.only,
                   "run only these experiments (ids as in results.json, or a prefix and '*', "
                   "e.g. cartpole-*)")
      ->type_name("NAME");
  paper
      ->add_option("--skip", cmd->paper.skip,
                   "leave these experiments out (ids or a prefix and '*', e.g. gym-pendulum-dyna*)")
      ->type_name("NAME");
  paper->add_flag("--quick", raw->quick,
                  "1 seed, 60-step episodes, unless --seeds/--steps say otherwise");
  paper->footer(TokenFooter(""));
  return paper;
}

CLI::App* AddSessions(CLI::App* app, CliCommand* cmd) {
  auto* sessions = app->add_subcommand(
      "sessions", "list the sessions of every node behind a sindyrl proxy, or of one daemon");
  sessions->add_option("--server", cmd->sessions.server, "http://HOST:PORT of the proxy or daemon")
      ->required()
      ->type_name("URL");
  sessions->add_flag("--json", cmd->sessions.json, "one JSON document instead of the table");
  sessions->footer(TokenFooter(""));
  return sessions;
}

void FinishSimulate(const CLI::App& sim, const RawOptions& raw, CliCommand* cmd) {
  cmd->kind = CliCommand::Kind::kSimulate;
  CheckEnv(raw.env);
  cmd->simulate.env = raw.env;
  cmd->simulate.seed = ParseUnsigned(raw.seed, "--seed", 0, UINT64_MAX);
  if (raw.init.empty() && !sim.count("--init")) return;
  // The names as the help writes them: theta_dot → THETADOT.
  std::vector<std::string> names;
  for (std::string n : MakeEnvironment(raw.env)->state_names()) {
    std::string upper;
    for (char c : n) {
      if (c != '_') upper += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    }
    names.push_back(upper);
  }
  try {
    cmd->simulate.init = ParseValues(raw.init, "--init", names);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

// --set planner.kind=KIND is --planner KIND (the body's planner is built for its kind, and the
// oracle, which has no session, plans with it too); a kind's name needs no JSON quotes. Takes
// it out of sets; returns the kind it names, if any.
std::optional<std::string> TakePlannerKind(std::vector<std::string>* sets) {
  std::optional<std::string> kind;
  for (auto it = sets->begin(); it != sets->end();) {
    if (it->rfind("planner.kind=", 0) != 0) {
      ++it;
      continue;
    }
    const auto value = nlohmann::json::parse(it->substr(13), nullptr, false);
    kind = value.is_string() ? value.get<std::string>() : it->substr(13);
    it = sets->erase(it);
  }
  return kind;
}

std::vector<std::pair<std::string, nlohmann::json>> ParseOverrides(
    const std::vector<std::string>& sets) {
  std::vector<std::pair<std::string, nlohmann::json>> out;
  for (const std::string& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw UsageError("--set: expected PATH=JSON, got '" + s + "'");
    }
    auto value = nlohmann::json::parse(s.substr(eq + 1), nullptr, false);
    if (value.is_discarded()) {
      throw UsageError("--set " + s.substr(0, eq) + ": the value is not JSON ('" +
                       s.substr(eq + 1) + "'); quote strings as \"...\"");
    }
    out.emplace_back(s.substr(0, eq), std::move(value));
  }
  return out;
}

// --noise and --pace: a finite number ≥ 0.
double NonNegative(const std::string& text, const std::string& flag) {
  double v = 0;
  std::string why;
  if (!ParseFiniteNumber(text, &v, &why)) throw UsageError(flag + ": " + why);
  if (v < 0) throw UsageError(flag + ": must be ≥ 0, got " + text);
  return v;
}

void FinishRun(const CLI::App& run, RawOptions raw, CliCommand* cmd) {
  cmd->kind = CliCommand::Kind::kRun;
  CheckEnv(raw.env);
  cmd->run.env = raw.env;
  try {
    FindAgent(cmd->run.agent);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--agent: ") + e.what());
  }
  const Agent& agent = FindAgent(cmd->run.agent);
  cmd->run.seed = ParseUnsigned(raw.seed, "--seed", 0, UINT64_MAX);
  const std::optional<std::string> set_kind = TakePlannerKind(&raw.sets);
  if (set_kind) {
    if (run.count("--planner") && *set_kind != raw.planner) {
      throw UsageError("--set planner.kind=" + *set_kind + " contradicts --planner " + raw.planner);
    }
    raw.planner = *set_kind;
  }
  if (!raw.sets.empty() && agent.driver != Agent::Driver::kSession) {
    throw UsageError("--set: agent " + cmd->run.agent + " has no session to configure");
  }
  if (run.count("--offline")) {
    if (!agent.offline) {
      throw UsageError("--offline: agent " + cmd->run.agent + " collects no offline dataset");
    }
    cmd->run.offline_transitions =
        static_cast<int>(ParseUnsigned(raw.offline, "--offline", 1, kMaxSteps));
  }
  if (run.count("--noise")) cmd->run.noise = NonNegative(raw.noise, "--noise");
  if (run.count("--steps")) {
    cmd->run.steps = static_cast<int>(ParseUnsigned(raw.steps, "--steps", 1, kMaxSteps));
  }
  if (run.count("--episodes")) {
    cmd->run.episodes = static_cast<int>(ParseUnsigned(raw.episodes, "--episodes", 1, 10000));
  }
  if (run.count("--pace")) cmd->run.pace = NonNegative(raw.pace, "--pace");
  if (run.count("--planner") || set_kind) {
    cmd->run.planner = ParsePlannerKind(raw.planner);
    if (!cmd->run.planner) {
      throw UsageError(std::string(run.count("--planner") ? "--planner" : "--set planner.kind") +
                       ": expected " + PlannerNames() + ", got '" + raw.planner + "'");
    }
    if (!agent.plans) throw UsageError("--planner: agent " + cmd->run.agent + " does not plan");
  }
  if (run.count("--server")) CheckServer(cmd->run.server);
  cmd->run.overrides = ParseOverrides(raw.sets);
  if (run.count("--out") && cmd->run_out.empty()) throw UsageError("--out: empty directory");
}

void FinishPaper(const CLI::App& paper, const RawOptions& raw, CliCommand* cmd) {
  cmd->kind = CliCommand::Kind::kPaper;
  if (raw.quick) {
    cmd->paper.seeds = 1;
    cmd->paper.steps = 60;
  }
  if (paper.count("--seeds")) {
    cmd->paper.seeds = static_cast<int>(ParseUnsigned(raw.seeds, "--seeds", 1, 1000));
  }
  if (paper.count("--steps")) {
    cmd->paper.steps = static_cast<int>(ParseUnsigned(raw.steps, "--steps", 1, kMaxSteps));
  }
  cmd->paper.jobs = static_cast<int>(ParseUnsigned(raw.jobs, "--jobs", 0, 256));
  try {
    SelectExperiments(cmd->paper.only, cmd->paper.skip);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--only: ") + e.what());
  }
  if (paper.count("--server")) {
    CheckServer(cmd->paper.server);
    cmd->paper.server_label = cmd->paper.server;
  }
  if (cmd->paper.out.empty()) throw UsageError("--out: empty directory");
}

}  // namespace

CliCommand ParseCli(const std::vector<std::string>& args) {
  CLI::App app{
      "sindyrl: the reference client of sindyrld (benchmarks, closed-loop runs, the "
      "study's experiments)",
      "sindyrl"};
  app.set_version_flag("--version", std::string("sindyrl ") + SINDYRL_VERSION);
  app.require_subcommand(1);

  CliCommand cmd;
  RawOptions raw;
  CLI::App* sim = AddSimulate(&app, &raw, &cmd);
  CLI::App* run = AddRun(&app, &raw, &cmd);
  CLI::App* paper = AddPaper(&app, &raw, &cmd);
  CLI::App* sessions = AddSessions(&app, &cmd);
  // After the subcommands: CLI11 copies a parent's footer into subcommands created later, and
  // simulate talks to no daemon.
  app.footer(TokenFooter(" (run, paper, sessions)"));

  if (args.size() > 1 && !args[1].empty() && args[1][0] != '-' && args[1] != "simulate" &&
      args[1] != "run" && args[1] != "paper" && args[1] != "sessions") {
    throw UsageError("unknown command '" + args[1] +
                     "'; expected simulate, run, paper or sessions");
  }
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    std::ostringstream out, err;
    const int code = app.exit(e, out, err);
    if (code == 0) {
      cmd.kind = CliCommand::Kind::kPrint;
      cmd.text = out.str();
      return cmd;
    }
    std::string message = err.str();
    while (!message.empty() && message.back() == '\n') message.pop_back();
    throw UsageError(message);
  }

  if (sim->parsed()) {
    FinishSimulate(*sim, raw, &cmd);
  } else if (run->parsed()) {
    FinishRun(*run, raw, &cmd);
  } else if (paper->parsed()) {
    FinishPaper(*paper, raw, &cmd);
  } else if (sessions->parsed()) {
    cmd.kind = CliCommand::Kind::kSessions;
    CheckServer(cmd.sessions.server);
  }
  return cmd;
}

namespace {

// Starts the embedded daemon when no server was given.
std::unique_ptr<EmbeddedDaemon> EnsureServer(std::string* server) {
  if (!server->empty()) return nullptr;
  auto daemon = EmbeddedDaemon::Start(FindDaemonBinary());
  *server = daemon->url();
  return daemon;
}

// One episode: "1000 steps in 0.42 s"; several: a line of totals, then one line per episode
// (the summary's own keys are the last episode's).
std::string HumanSummary(const nlohmann::ordered_json& s) {
  static constexpr const char* kMetrics[] = {"tracking_mse", "success", "upright_from_step",
                                             "return"};
  std::ostringstream out;
  out << s["env"].get<std::string>() << " / " << s["agent"].get<std::string>() << " / seed "
      << s["seed"] << ": ";
  if (!s.contains("episodes")) {
    out << s["steps"] << " steps in " << s["wall_seconds"].get<double>() << " s";
    for (const char* key : kMetrics) {
      if (s.contains(key)) out << ", " << key << " " << s[key].dump();
    }
    out << "\n";
  } else {
    out << s["episodes"].size() << " episodes of " << s["steps"] << " steps in "
        << s["wall_seconds"].get<double>() << " s in total\n";
    for (const auto& e : s["episodes"]) {
      out << "  episode " << e["episode"] << ":";
      for (const char* key : kMetrics) {
        if (e.contains(key)) out << " " << key << " " << e[key].dump() << ",";
      }
      out << " " << e["wall_seconds"].get<double>() << " s, env_steps " << e["env_steps"]
          << ", model_version " << e["model_version"] << "\n";
    }
  }
  for (const auto& line : s["final_equations"]) out << "  " << line.get<std::string>() << "\n";
  return out.str();
}

int Execute(CliCommand& cmd) {
  switch (cmd.kind) {
    case CliCommand::Kind::kPrint:
      std::cout << cmd.text;
      return 0;
    case CliCommand::Kind::kSimulate:
      Simulate(cmd.simulate, std::cout);
      return 0;
    case CliCommand::Kind::kRun: {
      std::unique_ptr<EmbeddedDaemon> daemon;
      if (FindAgent(cmd.run.agent).driver == Agent::Driver::kSession) {
        daemon = EnsureServer(&cmd.run.server);
      }
      std::unique_ptr<ProgressBoard> board;
      int slot = 0;
      if (ProgressBoard::IsTerminal(stderr)) {
        board = std::make_unique<ProgressBoard>(stderr, true);
        slot = board->Begin(
            cmd.run.env + " " + cmd.run.agent + " seed " + std::to_string(cmd.run.seed),
            cmd.run.steps.value_or(MakeEnvironment(cmd.run.env)->episode_steps()) *
                cmd.run.episodes);
        cmd.run.progress = [&](int done, int) { board->Update(slot, done); };
      }
      RunResult r = RunAgent(cmd.run);
      if (board) {
        board->End(slot, "finished");
        board.reset();
      }
      if (daemon) daemon->Stop();
      if (!cmd.run_out.empty()) WriteRunFiles(r, cmd.run_out);
      if (cmd.run_json) {
        std::cout << r.summary.dump() << "\n";
      } else {
        std::cout << HumanSummary(r.summary);
      }
      return 0;
    }
    case CliCommand::Kind::kPaper: {
      auto daemon = EnsureServer(&cmd.paper.server);
      cmd.paper.live_progress = ProgressBoard::IsTerminal(stderr);
      const int failed = RunPaper(cmd.paper, std::cout);
      if (daemon) daemon->Stop();
      return failed ? 1 : 0;
    }
    case CliCommand::Kind::kSessions:
      return PrintSessions(cmd.sessions, std::cout, std::cerr);
  }
  return 1;
}

}  // namespace

int RunCli(int argc, char** argv) {
  // A daemon that dies mid-request must surface as an error, not kill the client via SIGPIPE.
  std::signal(SIGPIPE, SIG_IGN);
  std::vector<std::string> args(argv, argv + argc);
  CliCommand cmd;
  try {
    cmd = ParseCli(args);
  } catch (const UsageError& e) {
    std::cerr << "sindyrl: " << e.what() << "\n";
    if (std::string(e.what()).find("--help") == std::string::npos) {
      std::cerr << "Run 'sindyrl --help' for usage.\n";
    }
    return 2;
  }
  try {
    return Execute(cmd);
  } catch (const std::exception& e) {
    std::cerr << "sindyrl: error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace sindyrl
