#pragma once
// `sindyrl paper`: every experiment of the study over N seeds, J runs at a time, each its own
// session. Writes results.json (every number), one directory per run (trajectory CSV, summary,
// model history), report.md and the PNG figures (gnuplot). The parts, all in client/paper/:
// schedule (the jobs), figures (a table of figures), report (report.md and results.json) and
// the report's sections (parameters, beyond, gradient, mechanics, dyna).

#include <optional>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "planner/planner.hpp"

namespace sindyrl {

struct Experiment {
  std::string id;  // "oscillator-sindy"
  std::string env;
  std::string agent;
  double noise = 0.0;                           // observation σ
  std::string title;                            // for the report
  int episodes = 1;                             // in one session (run --episodes)
  std::optional<PlannerOptions::Kind> planner;  // default: the environment's
  // Session fields set over the agent's body (run --set), e.g. model.derivative.
  std::vector<std::pair<std::string, nlohmann::json>> overrides;
  std::optional<int> offline;  // sindy-offline's dataset size (run --offline)

  Experiment With(const std::string& path, nlohmann::json value) const;
  Experiment Offline(int transitions) const;
  // An override's value, or null.
  nlohmann::json Setting(const std::string& path) const;
};

const std::vector<Experiment>& Experiments();
// The experiments `only` names (all when empty), in the table's order. A name is an id or a
// prefix ending in '*' ("cartpole-*"). Throws std::invalid_argument naming an unknown one.
// `skip` names experiments to leave out of that selection, the same way.
std::vector<int> SelectExperiments(const std::vector<std::string>& only,
                                   const std::vector<std::string>& skip = {});

struct PaperOptions {
  int seeds = 5;  // seeds 0..N-1
  std::string out = "results";
  std::string server;  // base URL of the daemon (the CLI starts one when not given)
  std::string server_label = "embedded";
  int jobs = 0;                   // runs at a time; 0: number of cores
  std::optional<int> steps;       // shorter episodes (smoke tests); default the spec's
  std::vector<std::string> only;  // --only: a subset of the experiments (ids or 'prefix*')
  std::vector<std::string> skip;  // --skip: experiments left out (ids or 'prefix*')
  bool live_progress = false;
};

// Returns the number of failed runs (0: all succeeded). Prints the report's path to `out`.
int RunPaper(const PaperOptions& options, std::ostream& out);

}  // namespace sindyrl
