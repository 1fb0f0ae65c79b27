#include "paper.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "agents.hpp"
#include "envs.hpp"
#include "http_client.hpp"
#include "progress.hpp"
#include "runner.hpp"
#include "simulate.hpp"

namespace sindyrl {

namespace fs = std::filesystem;
using nlohmann::json;
using nlohmann::ordered_json;

namespace {

// The study's table 1 (tracking MSE on its version of the oscillator), by agent. Its DQN
// learned online for one episode, as our dqn and dqn-ref do.
const std::map<std::string, double> kStudyMse = {
    {"sindy", 0.18}, {"nn", 0.17}, {"dqn", 11.15}, {"dqn-ref", 11.15}};

struct Job {
  int experiment = 0;
  uint64_t seed = 0;
  std::string dir;  // relative to the output directory
  std::optional<RunResult> result;
  std::string error;
};

std::string RunDir(const Experiment& e, uint64_t seed) {
  return "runs/" + e.id + "-seed" + std::to_string(seed);
}

struct Stats {
  int n = 0;
  double mean = NAN, std = NAN;
};

// Mean and sample standard deviation (n − 1; 0 for one value).
Stats Summarize(const std::vector<double>& v) {
  Stats s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / s.n;
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.std = s.n > 1 ? std::sqrt(ss / (s.n - 1)) : 0.0;
  return s;
}

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "—";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// Single-quoted for a POSIX shell.
std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Single-quoted for gnuplot ('' is a quote inside).
std::string GpQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

void WriteFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p);
  out << text;
  if (!out) throw std::runtime_error("cannot write '" + p.string() + "'");
}

std::vector<const Job*> JobsOf(const std::vector<Job>& jobs, int experiment) {
  std::vector<const Job*> out;
  for (const Job& j : jobs) {
    if (j.experiment == experiment) out.push_back(&j);
  }
  return out;
}

int ExperimentIndex(const std::string& id) {
  const auto& ex = Experiments();
  for (size_t i = 0; i < ex.size(); ++i) {
    if (ex[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

// ω² ≈ −(coefficient of p in v'), γ ≈ −(coefficient of v in v'), per recorded model.
std::vector<std::array<double, 3>> ParameterEstimates(const RunResult& r, double dt) {
  std::vector<std::array<double, 3>> out;
  for (const json& m : r.models) {
    const json& model = m["model"];
    // nn models have null features and coefficients.
    if (!model.contains("features") || !model["features"].is_array() ||
        !model.contains("coefficients") || !model["coefficients"].is_array()) {
      continue;
    }
    const auto features = model["features"].get<std::vector<std::string>>();
    const auto states = model["state_names"].get<std::vector<std::string>>();
    const auto fp = std::find(features.begin(), features.end(), "p");
    const auto fv = std::find(features.begin(), features.end(), "v");
    const auto sv = std::find(states.begin(), states.end(), "v");
    if (fp == features.end() || fv == features.end() || sv == states.end()) continue;
    const json& row = model["coefficients"][sv - states.begin()];
    out.push_back({m["step"].get<double>() * dt, -row[fp - features.begin()].get<double>(),
                   -row[fv - features.begin()].get<double>()});
  }
  return out;
}

// ---- figures ----

struct Figure {
  std::string file;  // figures/<file>.png
  std::string caption;
};

std::string GpHeader(const std::string& png, int width, int height) {
  std::ostringstream gp;
  gp << "set terminal pngcairo size " << width << "," << height << " font 'Sans,10'\n"
     << "set output " << GpQuote(png) << "\n"
     << "set datafile separator ','\n"
     << "set grid\n"
     << "set key outside right top\n";
  return gp.str();
}

std::vector<Figure> MakeFigures(const fs::path& out, const std::vector<Job>& jobs,
                                std::vector<std::string>* warnings) {
  std::vector<Figure> figures;
  fs::create_directories(out / "figures");
  struct Script {
    std::string name, text, caption;
  };
  std::vector<Script> scripts;

  auto ok_runs = [&](const std::string& id) {
    std::vector<const Job*> v;
    const int e = ExperimentIndex(id);
    if (e < 0) return v;
    for (const Job* j : JobsOf(jobs, e)) {
      if (j->result) v.push_back(j);
    }
    return v;
  };

  // Figs 5 and 6: pendulum angle vs time, online vs offline.
  auto pendulum = [&](const std::string& id, const std::string& name, const std::string& what) {
    const auto runs = ok_runs(id);
    if (runs.empty()) return;
    std::ostringstream gp;
    gp << GpHeader("figures/" + name + ".png", 1000, 500);
    // |wrap(θ − π)|: 0 upright, π hanging; continuous in θ, so a spinning pendulum stays
    // readable where the unwrapped θ would run off the plot.
    gp << "set title " << GpQuote(what) << " noenhanced\n"
       << "set xlabel 't (s)'\nset ylabel '|wrap({/Symbol q} - {/Symbol p})| (rad)'\n"
       << "set yrange [0:3.3]\n"
       << "wrap(a) = a - 2*pi*floor((a + pi)/(2*pi))\n"
       << "set arrow from graph 0, first 0.3 to graph 1, first 0.3 nohead dt 2 lc 'gray'\n"
       << "set label 'success band' at graph 0.01, first 0.38 tc 'gray'\n"
       << "plot ";
    for (size_t i = 0; i < runs.size(); ++i) {
      gp << (i ? ", \\\n     " : "") << GpQuote(runs[i]->dir + "/trajectory.csv")
         << " every ::1 using 1:(abs(wrap($2 - pi))) with lines lw 1.5 title 'seed "
         << runs[i]->seed << "'";
    }
    gp << "\n";
    scripts.push_back({name, gp.str(), what});
  };
  pendulum("pendulum-sindy", "fig5_pendulum_online",
           "Pendulum swing-up, online SINDy-RL (noisy observations, sigma = 0.01)");
  pendulum("pendulum-sindy-offline", "fig6_pendulum_offline",
           "Pendulum swing-up, SINDy fitted once offline (noise-free)");

  // Fig 7: oscillator tracking, first seed of every agent: the planning agents above, the
  // DQN baselines below (their swings would flatten the others' curves on one axis).
  {
    const std::vector<std::vector<const char*>> panels = {
        {"oscillator-sindy", "oscillator-nn", "oscillator-ls", "oscillator-oracle",
         "oscillator-zero"},
        {"oscillator-dqn", "oscillator-dqn-ref", "oscillator-dqn-ref-trained"}};
    std::vector<std::string> plots;
    for (const auto& ids : panels) {
      std::ostringstream plot;
      for (const char* id : ids) {
        const auto runs = ok_runs(id);
        if (runs.empty()) continue;
        const Experiment& e = Experiments()[ExperimentIndex(id)];
        plot << ", \\\n     " << GpQuote(runs[0]->dir + "/trajectory.csv")
             << " every ::1 using 1:2 with lines lw 1.2 title " << GpQuote(e.agent);
      }
      if (!plot.str().empty()) plots.push_back(plot.str());
    }
    if (!plots.empty()) {
      std::ostringstream gp;
      const std::string caption = "Oscillator tracking (first seed): p(t) against p_ref(t)";
      gp << GpHeader("figures/fig7_oscillator_tracking.png", 1100, plots.size() > 1 ? 850 : 500)
         << "set multiplot layout " << plots.size() << ",1 title " << GpQuote(caption)
         << " noenhanced\n"
         << "set ylabel 'p'\nset samples 2000\n"
         << "set lmargin at screen 0.07\nset rmargin at screen 0.84\n";  // panels aligned
      for (size_t i = 0; i < plots.size(); ++i) {
        if (i + 1 == plots.size()) gp << "set xlabel 't (s)'\n";
        gp << "plot sin(2*pi*x/10) with lines lw 2 lc 'black' dt 2 title 'p_{ref}'" << plots[i]
           << "\n";
      }
      gp << "unset multiplot\n";
      scripts.push_back({"fig7_oscillator_tracking", gp.str(), caption});
    }
  }

  // Fig 3: the true ω²(t), γ(t) with SINDy-RL's online estimates over them.
  {
    const auto runs = ok_runs("oscillator-sindy");
    std::ostringstream est;
    int blocks = 0;
    std::vector<uint64_t> seeds;
    for (const Job* j : runs) {
      const auto points = ParameterEstimates(*j->result, 0.05);
      if (points.empty()) continue;
      est << "# seed " << j->seed << "\n";
      for (const auto& p : points) {
        est << FormatNumber(p[0]) << ',' << FormatNumber(p[1]) << ',' << FormatNumber(p[2]) << '\n';
      }
      est << "\n\n";
      seeds.push_back(j->seed);
      ++blocks;
    }
    if (blocks > 0) {
      WriteFile(out / "figures/fig3_estimates.csv", est.str());
      std::ostringstream sched;
      double t_end = 0;
      for (const Job* j : runs) t_end = std::max(t_end, j->result->rows.back().t);
      for (int k = 0; k * 0.05 <= t_end + 1e-9; ++k) {
        const double t = k * 0.05;
        sched << FormatNumber(t) << ',' << FormatNumber(OscillatorOmega2(t)) << ','
              << FormatNumber(OscillatorGamma(t)) << '\n';
      }
      WriteFile(out / "figures/fig3_schedule.csv", sched.str());
      const std::string caption =
          "Oscillator parameters: true schedule and online SINDy-RL estimates";
      std::ostringstream gp;
      gp << GpHeader("figures/fig3_parameters.png", 1000, 700) << "set multiplot layout 2,1 title "
         << GpQuote(caption + " (each estimate at the time its fit became available)")
         << " noenhanced\n";
      for (int panel = 0; panel < 2; ++panel) {
        const int col = panel == 0 ? 2 : 3;
        gp << "set ylabel " << GpQuote(panel == 0 ? "{/Symbol w}^2" : "{/Symbol g}") << "\n"
           << (panel == 1 ? "set xlabel 't (s)'\n" : "")
           << "plot 'figures/fig3_schedule.csv' using 1:" << col
           << " with lines lw 2.5 lc 'black' title 'true'";
        for (int b = 0; b < blocks; ++b) {
          gp << ", \\\n     'figures/fig3_estimates.csv' index " << b << " using 1:" << col
             << " with linespoints pt 7 ps 0.5 title 'seed " << seeds[b] << "'";
        }
        gp << "\n";
      }
      gp << "unset multiplot\n";
      scripts.push_back({"fig3_parameters", gp.str(), caption});
    }
  }

  for (const Script& s : scripts) {
    const fs::path gp = out / "figures" / (s.name + ".gp");
    WriteFile(gp, s.text);
    const std::string cmd = "cd " + ShellQuote(out.string()) + " && gnuplot " +
                            ShellQuote("figures/" + s.name + ".gp") + " 1>&2";
    const int rc = std::system(cmd.c_str());
    if (rc != 0) {
      warnings->push_back("gnuplot failed on figures/" + s.name + ".gp (status " +
                          std::to_string(rc) + "); is gnuplot-nox installed?");
      continue;
    }
    figures.push_back({s.name + ".png", s.caption});
  }
  return figures;
}

// ---- report ----

std::string PerSeedCell(const Job* j, const std::string& key, int digits) {
  if (!j->result) return "failed";
  const auto& s = j->result->summary;
  if (!s.contains(key) || s[key].is_null()) return "—";
  if (s[key].is_boolean()) return s[key].get<bool>() ? "yes" : "no";
  if (s[key].is_number_integer()) return std::to_string(s[key].get<int64_t>());
  return Fixed(s[key].get<double>(), digits);
}

// Thousands separated by commas, as the report's prose writes them.
std::string Count(int64_t n) {
  std::string digits = std::to_string(n), out;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

// Three significant digits (losses span orders of magnitude).
std::string Significant(double v) {
  if (!std::isfinite(v)) return "—";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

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
  for (size_t i = 0; i < ex.size(); ++i) {
    const Experiment& e = ex[i];
    const bool nn = e.agent == "nn";
    const bool dqn = e.agent.rfind("dqn", 0) == 0;
    if (!e.enabled || (!nn && !dqn)) continue;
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

std::string Report(const PaperOptions& options, const std::vector<Job>& jobs,
                   const std::vector<Figure>& figures, const json& daemon,
                   const std::vector<std::string>& warnings, double seconds) {
  const auto& ex = Experiments();
  std::ostringstream md;
  std::time_t now = std::time(nullptr);
  char date[64];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  md << "# sindyrl: the study's experiments\n\n"
     << "Generated by `sindyrl paper --seeds " << options.seeds
     << (options.steps ? " --steps " + std::to_string(*options.steps) : std::string()) << "` on "
     << date << " against "
     << (daemon.is_object() ? daemon.value("name", "?") + " " + daemon.value("version", "?")
                            : std::string("?"))
     << " (" << options.server_label << "), in " << Fixed(seconds, 0)
     << " s. Environments, costs and metrics: `docs/environments.md`; settings and their "
        "reasons: `docs/experiments.md`. Every number is in `results.json`; each run's "
        "trajectory is in `runs/<experiment>-seed<S>/trajectory.csv`.\n\n";
  if (options.steps) {
    md << "**Shortened episodes (" << *options.steps
       << " steps): a smoke test, not the study's experiment.**\n\n";
  }

  // Table 1.
  md << "## Table 1: oscillator tracking MSE\n\n"
     << "Mean ± sample standard deviation over seeds of (1/T)·Σ_{k=1..T} (p_k − p_ref(t_k))² on "
        "the true states. The study's numbers are on its own version of the oscillator.\n\n"
     << "\"Trained on\": the environment steps the agent learned from up to the end of the scored "
        "episode (the study's agents: one episode of 1,000); — for agents that learn nothing.\n\n"
     << "| agent | experiment | tracking MSE (ours) | seeds | trained on | study |\n"
        "|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < ex.size(); ++i) {
    const Experiment& e = ex[i];
    if (e.env != "oscillator") continue;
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
    std::string ours = !e.enabled ? "not run: " + e.pending
                                  : (st.n ? Fixed(st.mean, 4) + " ± " + Fixed(st.std, 4) : "—");
    if (failed) ours += " (" + std::to_string(failed) + " failed)";
    const auto study = kStudyMse.find(e.agent);
    md << "| " << e.title << " | `" << e.id << "` | " << ours << " | " << st.n << " | "
       << TrainedOn(e, JobsOf(jobs, static_cast<int>(i))) << " | "
       << (study != kStudyMse.end() ? Fixed(study->second, 2) : "—") << " |\n";
  }
  md << "\nPer seed:\n\n| experiment |";
  for (int s = 0; s < options.seeds; ++s) md << " seed " << s << " |";
  md << "\n|---|";
  for (int s = 0; s < options.seeds; ++s) md << "---|";
  md << "\n";
  for (size_t i = 0; i < ex.size(); ++i) {
    if (ex[i].env != "oscillator" || !ex[i].enabled) continue;
    md << "| `" << ex[i].id << "` |";
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      md << " " << PerSeedCell(j, "tracking_mse", 4) << " |";
    }
    md << "\n";
  }

  BaselineDetails(jobs, md);

  // Pendulum.
  md << "\n## Pendulum swing-up\n\n"
     << "Success: every one of the last 100 true states has |wrap(θ − π)| < 0.3. First upright "
        "step: the step from which the pendulum stays upright to the end (— if it never "
        "does).\n\n| experiment | σ | success | first upright step per seed | last-100 max "
        "error per seed (rad) |\n|---|---|---|---|---|\n";
  for (size_t i = 0; i < ex.size(); ++i) {
    const Experiment& e = ex[i];
    if (e.env != "pendulum" || !e.enabled) continue;
    int ok = 0, n = 0;
    std::string from, err;
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      ++n;
      if (j->result && j->result->summary.value("success", false)) ++ok;
      from += (from.empty() ? "" : ", ") + PerSeedCell(j, "upright_from_step", 0);
      err += (err.empty() ? "" : ", ") + PerSeedCell(j, "last100_max_error", 3);
    }
    md << "| " << e.title << " (`" << e.id << "`) | " << e.noise << " | " << ok << " / " << n
       << " | " << from << " | " << err << " |\n";
  }

  // Equations.
  md << "\n## Final equations of the SINDy models\n\n";
  for (size_t i = 0; i < ex.size(); ++i) {
    const Experiment& e = ex[i];
    if (!e.enabled || (e.agent != "sindy" && e.agent != "sindy-offline")) continue;
    md << "### " << e.title << " (`" << e.id << "`)\n\n";
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      md << "Seed " << j->seed << ":\n\n```\n";
      if (!j->result) {
        md << "(run failed: " << j->error << ")\n";
      } else {
        const auto& eq = j->result->summary["final_equations"];
        if (eq.empty()) md << "(no model fitted)\n";
        for (const auto& line : eq) md << line.get<std::string>() << "\n";
      }
      md << "```\n\n";
    }
  }

  md << "## Figures\n\n";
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
  ordered_json list = ordered_json::array();
  for (size_t i = 0; i < ex.size(); ++i) {
    const Experiment& e = ex[i];
    ordered_json item;
    item["id"] = e.id;
    item["env"] = e.env;
    item["agent"] = e.agent;
    item["noise"] = e.noise;
    item["enabled"] = e.enabled;
    if (!e.enabled) item["pending"] = e.pending;
    ordered_json runs = ordered_json::array();
    std::vector<double> mse, ret, from;
    int ok = 0, success = 0;
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      ordered_json r;
      r["seed"] = j->seed;
      r["dir"] = j->dir;
      if (!j->result) {
        r["error"] = j->error;
      } else {
        ++ok;
        for (const auto& [k, v] : j->result->summary.items()) r[k] = v;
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
    item["runs"] = runs;
    ordered_json agg;
    agg["completed"] = ok;
    auto stats = [](const std::vector<double>& v) {
      const Stats s = Summarize(v);
      return ordered_json{{"n", s.n},
                          {"mean", s.n ? json(s.mean) : json(nullptr)},
                          {"std", s.n ? json(s.std) : json(nullptr)}};
    };
    if (e.env == "oscillator") agg["tracking_mse"] = stats(mse);
    if (e.env == "pendulum") {
      agg["successes"] = success;
      agg["success_rate"] = ok ? json(static_cast<double>(success) / ok) : json(nullptr);
      agg["upright_from_step"] = stats(from);
    }
    if (e.env == "gym-pendulum") agg["return"] = stats(ret);
    item["aggregate"] = agg;
    list.push_back(item);
  }
  root["experiments"] = list;
  return root;
}

}  // namespace

const std::vector<Experiment>& Experiments() {
  static const std::vector<Experiment> experiments = {
      {"pendulum-sindy", "pendulum", "sindy", 0.01, "SINDy-RL online", true, ""},
      {"pendulum-sindy-offline", "pendulum", "sindy-offline", 0.0, "SINDy offline", true, ""},
      {"oscillator-sindy", "oscillator", "sindy", 0.0, "SINDy-RL online", true, ""},
      {"oscillator-nn", "oscillator", "nn", 0.0, "NN model", true, ""},
      {"oscillator-dqn", "oscillator", "dqn", 0.0, "DQN (state), online", true, ""},
      {"oscillator-dqn-ref", "oscillator", "dqn-ref", 0.0, "DQN (state + reference), online", true,
       ""},
      {"oscillator-dqn-ref-trained", "oscillator", "dqn-ref-trained", 0.0,
       "DQN (state + reference), trained 5 episodes first, scored greedy", true, ""},
      {"oscillator-ls", "oscillator", "ls", 0.0, "LS (ridge α = 1e-4)", true, ""},
      {"oscillator-oracle", "oscillator", "oracle", 0.0, "oracle (true model; spec ≈ 0.010)", true,
       ""},
      {"oscillator-zero", "oscillator", "zero", 0.0, "zero action (spec 0.50)", true, ""},
  };
  return experiments;
}

int RunPaper(const PaperOptions& options, std::ostream& out) {
  if (options.seeds < 1) throw std::invalid_argument("--seeds must be at least 1");
  const int jobs_at_once = options.jobs > 0
                               ? options.jobs
                               : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const fs::path root = options.out;
  std::error_code ec;
  fs::create_directories(root / "runs", ec);
  if (ec) {
    throw std::runtime_error("cannot create '" + (root / "runs").string() + "': " + ec.message());
  }
  const auto started = std::chrono::steady_clock::now();

  json daemon = nullptr;
  {
    HttpClient http(options.server);
    daemon = http.Get("/v1/version");
  }

  std::vector<Job> jobs;
  const auto& ex = Experiments();
  for (size_t i = 0; i < ex.size(); ++i) {
    if (!ex[i].enabled) continue;
    for (int s = 0; s < options.seeds; ++s) {
      Job j;
      j.experiment = static_cast<int>(i);
      j.seed = static_cast<uint64_t>(s);
      j.dir = RunDir(ex[i], j.seed);
      jobs.push_back(std::move(j));
    }
  }

  ProgressBoard board(stderr, options.live_progress);
  board.Log("paper: " + std::to_string(jobs.size()) + " runs, " + std::to_string(jobs_at_once) +
            " at a time, daemon " + options.server + ", output " + root.string());
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t i = next++; i < jobs.size(); i = next++) {
      Job& job = jobs[i];
      const Experiment& e = ex[job.experiment];
      RunOptions ro;
      ro.env = e.env;
      ro.agent = e.agent;
      ro.seed = job.seed;
      ro.noise = e.noise;
      ro.steps = options.steps;
      ro.server = options.server;
      ro.record_models = true;
      const int slot = board.Begin(e.id + " seed " + std::to_string(job.seed),
                                   options.steps.value_or(MakeEnvironment(e.env)->episode_steps()));
      ro.progress = [&board, slot](int done, int) { board.Update(slot, done); };
      try {
        RunResult r = RunEpisode(ro);
        WriteRunFiles(r, (root / job.dir).string());
        std::string outcome;
        const auto& s = r.summary;
        if (s.contains("tracking_mse") && s["tracking_mse"].is_number()) {
          outcome = "tracking MSE " + Fixed(s["tracking_mse"].get<double>(), 4);
        } else if (s.contains("success")) {
          outcome = std::string(s["success"].get<bool>() ? "success" : "no success") +
                    ", upright from step " +
                    (s["upright_from_step"].is_null()
                         ? std::string("—")
                         : std::to_string(s["upright_from_step"].get<int>()));
        } else if (s.contains("return")) {
          outcome = "return " + Fixed(s["return"].get<double>(), 1);
        }
        job.result = std::move(r);
        board.End(slot, outcome);
      } catch (const std::exception& err) {
        job.error = err.what();
        board.End(slot, std::string("FAILED: ") + err.what());
      }
    }
  };
  std::vector<std::thread> threads;
  for (int t = 0; t < std::min<int>(jobs_at_once, static_cast<int>(jobs.size())); ++t) {
    threads.emplace_back(worker);
  }
  for (auto& t : threads) t.join();

  std::vector<std::string> warnings;
  std::vector<Figure> figures;
  try {
    figures = MakeFigures(root, jobs, &warnings);
  } catch (const std::exception& err) {
    warnings.push_back(std::string("figures: ") + err.what());
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  WriteFile(root / "results.json", ResultsJson(options, jobs, daemon, seconds).dump(2) + "\n");
  WriteFile(root / "report.md", Report(options, jobs, figures, daemon, warnings, seconds));
  for (const auto& w : warnings) board.Log("warning: " + w);

  int failed = 0;
  for (const Job& j : jobs) failed += j.result ? 0 : 1;
  out << "report: " << (root / "report.md").string() << "\n";
  if (failed) {
    out << failed << " of " << jobs.size() << " runs failed (see the report's Problems)\n";
  }
  return failed;
}

}  // namespace sindyrl
