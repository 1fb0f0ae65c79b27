#include "paper/report.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <functional>
#include <map>
#include <sstream>

#include "agents.hpp"
#include "names.hpp"
#include "paper/beyond.hpp"
#include "paper/dyna.hpp"
#include "paper/gradient.hpp"
#include "paper/mechanics.hpp"
#include "paper/parameters.hpp"
#include "paper/stats.hpp"

namespace sindyrl {

using nlohmann::json;
using nlohmann::ordered_json;

namespace {

// The study's table 1 (tracking MSE on its version of the oscillator), by agent. Its DQN
// learned online for one episode, as our dqn and dqn-ref do.
const std::map<std::string, double> kStudyMse = {
    {names::kSindy, 0.18}, {names::kNn, 0.17}, {names::kDqn, 11.15}, {names::kDqnRef, 11.15}};

std::string PerSeedCell(const Job* j, const std::string& key, int digits) {
  if (!j->result) return "failed";
  const auto& s = j->result->summary;
  if (!s.contains(key) || s[key].is_null()) return "—";
  if (s[key].is_boolean()) return s[key].get<bool>() ? "yes" : "no";
  if (s[key].is_number_integer()) return std::to_string(s[key].get<int64_t>());
  return Fixed(s[key].get<double>(), digits);
}

}  // namespace

std::string UprightCell(const Job* j) {
  if (!j->result) return "failed";
  const auto& s = j->result->summary;
  // A run that fails has not swung up, even if it ends upright for a few steps.
  if (!s.value("success", false) || !s["upright_from_step"].is_number()) return "—";
  return std::to_string(s["upright_from_step"].get<int64_t>());
}

std::string Slug(const std::string& heading) {
  std::string out;
  for (const char c : heading) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    } else if (c == ' ' || c == '-') {
      out += '-';
    } else if (c == '_') {
      out += '_';
    }
  }
  return out;
}

namespace {

// Environment steps a session agent learned from: its training episodes and the scored one.
std::string TrainedOn(const Experiment& e, const std::vector<const Job*>& runs) {
  const Agent& agent = FindAgent(e.agent);
  if (agent.driver != Agent::Driver::kSession) return "—";
  for (const Job* j : runs) {
    if (!j->result) continue;
    const int64_t steps = j->result->summary["steps"].get<int64_t>();
    const int64_t before = steps * agent.training_episodes;
    if (before == 0) return Count(steps);
    return Count(before + steps) + " (" + Count(before) + " before the scored episode)";
  }
  return "—";
}

// What each baseline's learner did over the episode, per seed: the nn model's fits, the DQN's
// replay and gradient steps (from the daemon's final GET .../model).
void BaselineDetails(const std::vector<Job>& jobs, std::ostringstream& md) {
  const auto& ex = Experiments();
  bool any = false;
  for (const size_t i : ExperimentsIn(jobs)) {
    const Experiment& e = ex[i];
    const bool nn = e.agent == names::kNn;
    const bool dqn = e.agent.rfind(names::kDqn, 0) == 0;
    if (!nn && !dqn) continue;
    if (!any) {
      md << "\n## Baselines: what the learners did (per seed)\n\n";
      any = true;
    }
    md << "`" << e.id << "`:\n\n";
    if (nn) {
      md << "| seed | fits | gradient steps | total fit time (s) | final loss (standardised MSE) | "
            "architecture |\n|---|---|---|---|---|---|\n";
    } else {
      md << "| seed | transitions | gradient steps | target syncs | final ε | TD loss (moving "
            "average) | architecture |\n|---|---|---|---|---|---|---|\n";
    }
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      md << "| " << j->seed << " | ";
      if (!j->result) {
        md << "failed |\n";
        continue;
      }
      if (nn) {
        double seconds = 0;
        json last = nullptr;
        for (const json& m : j->result->models) {
          const json& model = m["model"];
          if (!model.contains("fit")) continue;
          seconds += model["fit"].value("seconds", 0.0);
          last = model;
        }
        if (last.is_null()) {
          md << "0 | — | — | — | — |\n";
          continue;
        }
        md << last["version"].get<int64_t>() << " | "
           << Count(last["fit"]["total_steps"].get<int64_t>()) << " | " << Fixed(seconds, 2)
           << " | "
           << (last["fit"]["loss"].is_number() ? Significant(last["fit"]["loss"].get<double>())
                                               : "—")
           << " | " << last["network"].value("architecture", "?") << " |\n";
      } else {
        const auto& s = j->result->summary;
        if (!s.contains("agent_report")) {
          md << "— | — | — | — | — | — |\n";
          continue;
        }
        const auto& a = s["agent_report"];
        md << Count(a["transitions"].get<int64_t>()) << " | "
           << Count(a["gradient_steps"].get<int64_t>()) << " | " << a["target_syncs"].get<int64_t>()
           << " | " << Fixed(a["epsilon"].get<double>(), 3) << " | "
           << (a["loss"].is_number() ? Significant(a["loss"].get<double>()) : "—") << " | "
           << a["architecture"].get<std::string>() << ", " << a["observation"].get<std::string>()
           << " |\n";
      }
    }
    md << "\n";
  }
}

void OscillatorTables(const PaperOptions& options, const std::vector<Job>& jobs,
                      std::ostringstream& md) {
  const auto& ex = Experiments();
  md << "## Table 1: oscillator tracking MSE\n\n"
     << "Mean ± sample standard deviation over seeds of (1/T)·Σ_{k=1..T} (p_k − p_ref(t_k))² on "
        "the true states. The study's numbers are on its own version of the oscillator.\n\n"
     << "\"Trained on\": the environment steps the agent learned from up to the end of the scored "
        "episode (the study's agents: one episode of 1,000); — for agents that learn nothing.\n\n"
     << "| agent | experiment | tracking MSE (ours) | seeds | trained on | study |\n"
        "|---|---|---|---|---|---|\n";
  for (const size_t i : ExperimentsIn(jobs)) {
    const Experiment& e = ex[i];
    if (ReportOf(e.env).headline != EnvReport::Headline::kTrackingMse) continue;
    std::vector<double> v;
    int failed = 0;
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      if (!j->result) {
        ++failed;
        continue;
      }
      const auto& s = j->result->summary;
      if (s.contains("tracking_mse") && s["tracking_mse"].is_number()) {
        v.push_back(s["tracking_mse"].get<double>());
      }
    }
    const Stats st = Summarize(v);
    std::string ours = st.n ? Fixed(st.mean, 4) + " ± " + Fixed(st.std, 4) : "—";
    if (failed) ours += " (" + std::to_string(failed) + " failed)";
    // The study's figure belongs to its method only, not to rows that change the settings.
    const auto study = e.overrides.empty() ? kStudyMse.find(e.agent) : kStudyMse.end();
    md << "| " << e.title << " | `" << e.id << "` | " << ours << " | " << st.n << " | "
       << TrainedOn(e, JobsOf(jobs, static_cast<int>(i))) << " | "
       << (study != kStudyMse.end() ? Fixed(study->second, 2) : "—") << " |\n";
  }
  md << "\nPer seed:\n\n| experiment |";
  for (int s = 0; s < options.seeds; ++s) md << " seed " << s << " |";
  md << "\n|---|";
  for (int s = 0; s < options.seeds; ++s) md << "---|";
  md << "\n";
  for (const size_t i : ExperimentsIn(jobs)) {
    if (ReportOf(ex[i].env).headline != EnvReport::Headline::kTrackingMse) continue;
    md << "| `" << ex[i].id << "` |";
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      md << " " << PerSeedCell(j, "tracking_mse", 4) << " |";
    }
    md << "\n";
  }

  BaselineDetails(jobs, md);
}

void PendulumTable(const std::vector<Job>& jobs, std::ostringstream& md) {
  const auto& ex = Experiments();
  md << "\n## Pendulum swing-up\n\n"
     << "Success: every one of the last 100 true states has |wrap(θ − π)| < 0.3. First upright "
        "step: for a run that succeeds, the step from which the pendulum stays upright to the "
        "end; — for a run that fails (one that comes up in its last steps has not swung "
        "up).\n\n| experiment | σ | success | first upright step per seed | last-100 max "
        "error per seed (rad) |\n|---|---|---|---|---|\n";
  for (const size_t i : ExperimentsIn(jobs)) {
    const Experiment& e = ex[i];
    if (ReportOf(e.env).headline != EnvReport::Headline::kSwingUp) continue;
    int ok = 0, n = 0;
    std::string from, err;
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      ++n;
      if (j->result && j->result->summary.value("success", false)) ++ok;
      from += (from.empty() ? "" : ", ") + UprightCell(j);
      err += (err.empty() ? "" : ", ") + PerSeedCell(j, "last100_max_error", 3);
    }
    md << "| " << e.title << " (`" << e.id << "`) | " << e.noise << " | " << ok << " / " << n
       << " | " << from << " | " << err << " |\n";
  }
}

// The study's environments; the cart-pole's are in "Beyond the study".
void StudyEquations(const std::vector<Job>& jobs, std::ostringstream& md) {
  const auto& ex = Experiments();
  md << "\n## Final equations of the SINDy models\n\n";
  for (const size_t i : ExperimentsIn(jobs)) {
    const Experiment& e = ex[i];
    if (e.agent != names::kSindy && e.agent != names::kSindyOffline) continue;
    if (!ReportOf(e.env).study) continue;
    WriteFinalEquations(JobsOf(jobs, static_cast<int>(i)), e.title + " (<code>" + e.id + "</code>)",
                        md);
  }
}

// "m ± s" of a key over an experiment's completed runs, or "".
std::string MeanStdOf(const std::vector<Job>& jobs, const char* id, const char* key, int digits) {
  const int i = ExperimentIndex(id);
  if (i < 0) return "";
  std::vector<double> v;
  for (const Job* j : JobsOf(jobs, i)) {
    if (j->result && j->result->summary.contains(key) && j->result->summary[key].is_number()) {
      v.push_back(j->result->summary[key].get<double>());
    }
  }
  const Stats st = Summarize(v);
  return st.n ? Fixed(st.mean, digits) + " ± " + Fixed(st.std, digits) : "";
}

std::string SwingUps(const std::vector<Job>& jobs, const char* id) {
  const int i = ExperimentIndex(id);
  if (i < 0 || JobsOf(jobs, i).empty()) return "";
  int ok = 0, n = 0;
  for (const Job* j : JobsOf(jobs, i)) {
    ++n;
    ok += j->result && j->result->summary.value("success", false);
  }
  return std::to_string(ok) + " of " + std::to_string(n);
}

// The findings first: each section's headline figure, linked to the section.
void Summary(const std::vector<Job>& jobs, const std::vector<Figure>& figures,
             const std::vector<LqrBalance>& lqr, const std::vector<MechanicsFit>& fits,
             std::ostream& md) {
  std::vector<std::pair<std::string, std::string>> lines;  // heading, headline
  const std::string sindy = MeanStdOf(jobs, "oscillator-sindy", "tracking_mse", 4);
  if (!sindy.empty()) {
    std::string line = "SINDy-RL online: tracking MSE " + sindy + " (study 0.18)";
    const std::string nn = MeanStdOf(jobs, "oscillator-nn", "tracking_mse", 4);
    if (!nn.empty()) line += "; NN model " + nn + " (study 0.17)";
    lines.push_back({"Table 1: oscillator tracking MSE", line});
  }
  const std::string online = SwingUps(jobs, "pendulum-sindy");
  if (!online.empty()) {
    std::string line = "online SINDy-RL (σ = 0.01) swings up in " + online + " seeds";
    const std::string offline = SwingUps(jobs, "pendulum-sindy-offline");
    if (!offline.empty()) line += ", SINDy fitted once offline in " + offline;
    lines.push_back({"Pendulum swing-up", line});
  }
  if (const std::string r = RecoveredHeadline(jobs); !r.empty()) {
    lines.push_back({"Recovered parameters", r});
  }
  if (const std::string b = BeyondHeadline(jobs); !b.empty()) {
    lines.push_back({"Beyond the study", b});
  }
  if (const std::string g = GradientHeadline(jobs, lqr); !g.empty()) {
    lines.push_back({"Gradient-based planning", g});
  }
  if (const std::string m = MassMatrixHeadline(fits); !m.empty()) {
    lines.push_back({"Mass-matrix models", m});
  }
  if (const std::string d = DynaHeadline(jobs); !d.empty()) {
    lines.push_back({"Policies learned in the model", d});
  }
  lines.push_back({"What each experiment cost", CostsHeadline(jobs)});
  lines.push_back({"Figures", std::to_string(figures.size()) + " drawn"});
  int failed = 0;
  for (const Job& j : jobs) failed += j.result ? 0 : 1;
  md << "## Summary\n\n";
  for (const auto& [heading, line] : lines) {
    md << "- [" << heading << "](#" << Slug(heading) << "): " << line << ".\n";
  }
  if (failed) md << "- [Problems](#problems): " << failed << " runs failed.\n";
  md << "\n";
}

std::string OnlyFlag(const PaperOptions& options) {
  std::string flag;
  for (const auto& name : options.only) flag += (flag.empty() ? " --only " : " ") + name;
  return flag;
}

}  // namespace

void WriteFinalEquations(const std::vector<const Job*>& runs, const std::string& title,
                         std::ostream& md) {
  // Seeds whose equations read the same share one block, in the order they first appear.
  std::vector<std::pair<std::string, std::vector<uint64_t>>> blocks;
  for (const Job* j : runs) {
    std::string text;
    if (!j->result) {
      text = "(run failed: " + j->error + ")\n";
    } else {
      const auto& eq = j->result->summary["final_equations"];
      if (eq.empty()) text = "(no model fitted)\n";
      for (const auto& line : eq) text += line.get<std::string>() + "\n";
    }
    auto same =
        std::find_if(blocks.begin(), blocks.end(), [&](const auto& b) { return b.first == text; });
    if (same == blocks.end()) {
      blocks.push_back({text, {j->seed}});
    } else {
      same->second.push_back(j->seed);
    }
  }
  const auto seeds = [](const std::vector<uint64_t>& v, bool capital) {
    std::string out = std::string(capital ? "S" : "s") + (v.size() == 1 ? "eed " : "eeds ");
    for (size_t k = 0; k < v.size(); ++k) out += (k ? ", " : "") + std::to_string(v[k]);
    return out;
  };
  std::vector<uint64_t> all;
  for (const Job* j : runs) all.push_back(j->seed);
  // Folded: the blocks of every experiment would push the figures screens away.
  md << "<details><summary>" << title << ": "
     << (all.size() == 1      ? std::string()
         : blocks.size() == 1 ? std::string("the same equations in ")
                              : std::to_string(blocks.size()) + " different sets of equations in ")
     << seeds(all, false) << "</summary>\n\n";
  for (const auto& [text, of] : blocks) {
    md << seeds(of, true) << ":\n\n```\n" << text << "```\n\n";
  }
  md << "</details>\n\n";
}

std::string Report(const PaperOptions& options, const std::vector<Job>& jobs,
                   const std::vector<Figure>& figures, const json& daemon,
                   const std::vector<std::string>& warnings, double seconds,
                   const std::vector<LqrBalance>& lqr, const std::vector<MechanicsFit>& fits) {
  const auto& ex = Experiments();
  std::ostringstream md;
  std::time_t now = std::time(nullptr);
  char date[64];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  md << "# sindyrl: the study's experiments\n\n"
     << "Generated by `sindyrl paper --seeds " << options.seeds
     << (options.steps ? " --steps " + std::to_string(*options.steps) : std::string())
     << OnlyFlag(options) << "` on " << date << " against "
     << (daemon.is_object() ? daemon.value("name", "?") + " " + daemon.value("version", "?")
                            : std::string("?"))
     << " (" << options.server_label << "), in " << Fixed(seconds, 0)
     << " s. Environments, costs and metrics: `docs/environments.md`; settings and their "
        "reasons: `docs/experiments.md`. Every number is in `results.json`; each run's "
        "trajectory is in `runs/<experiment>-seed<S>/trajectory.csv` (the last episode's; "
        "`trajectory_ep<E>.csv` per episode for runs of several episodes).\n\n";
  if (!options.only.empty()) {
    md << "Only the experiments named by `--only`:";
    for (const auto& name : options.only) md << " `" << name << "`";
    md << ".\n\n";
  }
  if (options.steps) {
    md << "**Shortened episodes (" << *options.steps
       << " steps): a smoke test, not the study's experiment.**\n\n";
  }

  // Whether some experiment's environment declares it.
  auto any_of_env = [&](const std::function<bool(const EnvReport&)>& declares) {
    for (const size_t i : ExperimentsIn(jobs)) {
      if (declares(ReportOf(ex[i].env))) return true;
    }
    return false;
  };
  using Headline = EnvReport::Headline;
  Summary(jobs, figures, lqr, fits, md);
  if (any_of_env([](const EnvReport& r) { return r.headline == Headline::kTrackingMse; })) {
    OscillatorTables(options, jobs, md);
  }
  if (any_of_env([](const EnvReport& r) { return r.headline == Headline::kSwingUp; })) {
    PendulumTable(jobs, md);
  }
  if (any_of_env([](const EnvReport& r) { return r.study; })) StudyEquations(jobs, md);
  WriteRecoveredParameters(jobs, md);
  WriteBeyondTheStudy(jobs, md);
  WriteGradientPlanning(jobs, lqr, md);
  WriteMassMatrixModels(jobs, fits, md);
  WriteDynaPolicies(jobs, md);
  WriteCosts(jobs, md);

  md << "\n## Figures\n\n";
  if (figures.empty()) md << "(none drawn)\n\n";
  for (const Figure& f : figures) {
    md << "![" << f.caption << "](figures/" << f.file << ")\n\n" << f.caption << ".\n\n";
  }

  std::vector<std::string> failures;
  for (const Job& j : jobs) {
    if (!j.result) {
      failures.push_back("`" + ex[j.experiment].id + "` seed " + std::to_string(j.seed) + ": " +
                         j.error);
    }
  }
  if (!failures.empty() || !warnings.empty()) {
    md << "## Problems\n\n";
    for (const auto& f : failures) md << "- run failed: " << f << "\n";
    for (const auto& w : warnings) md << "- " << w << "\n";
  }
  return md.str();
}

namespace {

// What an experiment's aggregate is made of, gathered from its finished runs' summaries.
struct RunTally {
  std::vector<double> mse, ret, from;  // tracking_mse, return, upright_from_step
  int ok = 0, success = 0;             // runs that finished, runs that succeeded
};

// results.json's runs of one experiment: each run's seed, directory and summary (or error),
// and its recovered parameters; `tally` gathers the numbers the aggregate reads.
ordered_json RunsJson(const Experiment& e, const std::vector<const Job*>& runs_of,
                      RunTally* tally) {
  auto& [mse, ret, from, ok, success] = *tally;
  ordered_json runs = ordered_json::array();
  for (const Job* j : runs_of) {
    ordered_json r;
    r["seed"] = j->seed;
    r["dir"] = j->dir;
    if (!j->result) {
      r["error"] = j->error;
    } else {
      ++ok;
      for (const auto& [k, v] : j->result->summary.items()) r[k] = v;
      if (ordered_json p = RunParameters(e, *j->result); !p.is_null()) r["parameters"] = p;
      const auto& s = j->result->summary;
      if (s.contains("tracking_mse") && s["tracking_mse"].is_number()) {
        mse.push_back(s["tracking_mse"].get<double>());
      }
      if (s.contains("return")) ret.push_back(s["return"].get<double>());
      if (s.value("success", false)) ++success;
      if (s.contains("upright_from_step") && s["upright_from_step"].is_number()) {
        from.push_back(s["upright_from_step"].get<double>());
      }
    }
    runs.push_back(r);
  }
  return runs;
}

// results.json's {n, mean, std} of a list.
ordered_json StatsJson(const std::vector<double>& v) {
  const Stats s = Summarize(v);
  return ordered_json{{"n", s.n},
                      {"mean", s.n ? json(s.mean) : json(nullptr)},
                      {"std", s.n ? json(s.std) : json(nullptr)}};
}

// The aggregate of the headline an experiment's environment declares, over its completed runs.
void AddHeadline(EnvReport::Headline headline, const std::vector<double>& mse,
                 const std::vector<double>& ret, const std::vector<double>& from, int success,
                 int ok, ordered_json* agg) {
  switch (headline) {
    case EnvReport::Headline::kTrackingMse:
      (*agg)["tracking_mse"] = StatsJson(mse);
      break;
    case EnvReport::Headline::kSwingUp:
      (*agg)["successes"] = success;
      (*agg)["success_rate"] = ok ? json(static_cast<double>(success) / ok) : json(nullptr);
      (*agg)["upright_from_step"] = StatsJson(from);
      break;
    case EnvReport::Headline::kReturn:
      (*agg)["return"] = StatsJson(ret);
      break;
    case EnvReport::Headline::kNone:
      break;
  }
}

// The environment steps after which the runs stay upright (the learning runs' step budget).
void AddStaysUpright(const std::vector<const Job*>& runs_of, ordered_json* agg) {
  int within = 0;
  std::vector<double> up;
  for (const Job* j : runs_of) {
    if (!j->result) continue;
    const int64_t steps = StepsUntilUpright(*j->result);
    if (steps < 0) continue;
    up.push_back(static_cast<double>(steps));
    if (steps <= kCartpoleStepBudget) ++within;
  }
  (*agg)["stays_upright_from_env_step"] = StatsJson(up);
  (*agg)["stays_upright_within_1000_steps"] = within;
}

}  // namespace

ordered_json ResultsJson(const PaperOptions& options, const std::vector<Job>& jobs,
                         const json& daemon, double seconds) {
  const auto& ex = Experiments();
  ordered_json root;
  root["generated_by"] = "sindyrl paper";
  root["client_version"] = SINDYRL_VERSION;
  root["daemon"] = daemon;
  root["server"] = options.server_label;
  root["seeds"] = options.seeds;
  root["steps"] = options.steps ? json(*options.steps) : json(nullptr);
  root["wall_seconds"] = seconds;
  root["study"] = {{"tracking_mse", kStudyMse}};
  if (!options.only.empty()) root["only"] = options.only;
  if (!options.skip.empty()) root["skip"] = options.skip;
  ordered_json list = ordered_json::array();
  for (const size_t i : ExperimentsIn(jobs)) {
    const Experiment& e = ex[i];
    ordered_json item;
    item["id"] = e.id;
    item["env"] = e.env;
    item["agent"] = e.agent;
    item["noise"] = e.noise;
    if (e.episodes > 1) item["episodes"] = e.episodes;
    if (e.planner) item["planner"] = PlannerKindName(*e.planner);
    RunTally tally;
    item["runs"] = RunsJson(e, JobsOf(jobs, static_cast<int>(i)), &tally);
    const auto& [mse, ret, from, ok, success] = tally;
    ordered_json agg;
    agg["completed"] = ok;
    const auto& stats = StatsJson;
    const EnvReport declared = ReportOf(e.env);
    AddHeadline(declared.headline, mse, ret, from, success, ok, &agg);
    const auto runs_of = JobsOf(jobs, static_cast<int>(i));
    if (e.episodes > 1) {
      // Per episode over seeds: the learning curve.
      ordered_json curve = ordered_json::array();
      for (int k = 0; k < e.episodes; ++k) {
        std::vector<double> v;
        for (const Job* j : runs_of) {
          if (!j->result || static_cast<int>(j->result->episodes.size()) <= k) continue;
          const auto& es = j->result->episodes[static_cast<size_t>(k)].summary;
          if (es.contains("return")) v.push_back(es["return"].get<double>());
          if (es.contains("tracking_mse")) v.push_back(es["tracking_mse"].get<double>());
        }
        ordered_json point = stats(v);
        point["episode"] = k + 1;
        curve.push_back(point);
      }
      agg["per_episode"] = curve;
    }
    if (declared.stays_upright) AddStaysUpright(runs_of, &agg);
    int64_t env_steps = 0, refits = 0;
    double wall = 0;
    for (const Job* j : runs_of) {
      const RunCost c = CostOf(*j);
      env_steps += c.env_steps;
      refits += c.refits;
      wall += c.wall_seconds;
    }
    agg["cost"] = {{"env_steps", env_steps}, {"refits", refits}, {"wall_seconds", wall}};
    item["aggregate"] = agg;
    list.push_back(item);
  }
  root["experiments"] = list;
  return root;
}

}  // namespace sindyrl
