#include "paper/figures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "agents.hpp"
#include "envs.hpp"
#include "names.hpp"
#include "paper/beyond.hpp"
#include "paper/gradient.hpp"
#include "paper/parameters.hpp"
#include "paper/stats.hpp"
#include "simulate.hpp"

namespace sindyrl {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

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

std::string GpHeader(const std::string& png, int width, int height) {
  std::ostringstream gp;
  gp << "set terminal pngcairo size " << width << "," << height << " font 'Sans,10'\n"
     << "set output " << GpQuote(png) << "\n"
     << "set datafile separator ','\n"
     << "set grid\n"
     << "set key outside right top\n";
  return gp.str();
}

// What a figure's drawing reads: the runs, and the directory its data files go under.
struct FigureInputs {
  const fs::path& out;
  const std::vector<Job>& jobs;
};

struct FigureRow;
// Returns the figure's gnuplot script, "" when none of its series ran. `caption` holds the row's
// caption; a drawing appends what only its runs can tell.
using DrawFigure = std::string (*)(const FigureRow& row, const FigureInputs& in,
                                   std::string* caption);

// One figure of the report.
struct FigureRow {
  std::string name;     // figures/<name>.png, drawn by figures/<name>.gp
  std::string caption;  // the report's caption (the drawing may add to it)
  // The experiments it draws (ids), by panel or curve group as its drawing reads them; empty
  // with `env` set: every experiment of that environment that ran, in the table's order.
  std::vector<std::vector<std::string>> series;
  std::string env;
  DrawFigure draw;
};

// The runs of an experiment that finished (none for an id not in the table).
std::vector<const Job*> OkRuns(const std::vector<Job>& jobs, const std::string& id) {
  std::vector<const Job*> v;
  const int e = ExperimentIndex(id);
  if (e < 0) return v;
  for (const Job* j : JobsOf(jobs, e)) {
    if (j->result) v.push_back(j);
  }
  return v;
}

// Figs 5 and 6: pendulum angle vs time, every seed of the row's one experiment; the caption is
// the title.
std::string DrawPendulumAngle(const FigureRow& row, const FigureInputs& in, std::string*) {
  const auto runs = OkRuns(in.jobs, row.series[0][0]);
  if (runs.empty()) return "";
  std::ostringstream gp;
  gp << GpHeader("figures/" + row.name + ".png", 1000, 500);
  // |wrap(θ − π)|: 0 upright, π hanging; continuous in θ, so a spinning pendulum stays
  // readable where the unwrapped θ would run off the plot.
  gp << "set title " << GpQuote(row.caption) << " noenhanced\n"
     << "set xlabel 't (s)'\nset ylabel '|wrap({/Symbol q} - {/Symbol p})| (rad)'\n"
     << "set yrange [0:3.3]\n"
     << "wrap(a) = a - 2*pi*floor((a + pi)/(2*pi))\n"
     << "set arrow from graph 0, first 0.3 to graph 1, first 0.3 nohead dt 2 lc 'gray'\n"
     << "set label 'success band' at graph 0.01, first 0.38 tc 'gray'\n"
     << "plot ";
  for (size_t i = 0; i < runs.size(); ++i) {
    gp << (i ? ", \\\n     " : "") << GpQuote(runs[i]->dir + "/trajectory.csv")
       << " every ::1 using 1:(abs(wrap($2 - pi))) with lines lw 1.5 title 'seed " << runs[i]->seed
       << "'";
  }
  gp << "\n";
  return gp.str();
}

// Fig 7: oscillator tracking, the first seed of every experiment, a panel per series; the
// caption is the title.
std::string DrawOscillatorTracking(const FigureRow& row, const FigureInputs& in, std::string*) {
  std::vector<std::string> plots;
  for (const auto& ids : row.series) {
    std::ostringstream plot;
    for (const std::string& id : ids) {
      const auto runs = OkRuns(in.jobs, id);
      if (runs.empty()) continue;
      const Experiment& e = Experiments()[ExperimentIndex(id)];
      plot << ", \\\n     " << GpQuote(runs[0]->dir + "/trajectory.csv")
           << " every ::1 using 1:2 with lines lw 1.2 title " << GpQuote(e.agent);
    }
    if (!plot.str().empty()) plots.push_back(plot.str());
  }
  if (plots.empty()) return "";
  std::ostringstream gp;
  gp << GpHeader("figures/" + row.name + ".png", 1100, plots.size() > 1 ? 850 : 500)
     << "set multiplot layout " << plots.size() << ",1 title " << GpQuote(row.caption)
     << " noenhanced\n"
     << "set ylabel 'p'\nset samples 2000\n"
     << "set lmargin at screen 0.07\nset rmargin at screen 0.84\n";  // panels aligned
  for (size_t i = 0; i < plots.size(); ++i) {
    if (i + 1 == plots.size()) gp << "set xlabel 't (s)'\n";
    gp << "plot sin(2*pi*x/10) with lines lw 2 lc 'black' dt 2 title 'p_{ref}'" << plots[i] << "\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

// Fig 3: the true ω²(t), γ(t) with the online estimates over them: the first experiment's
// forward differences (points; its runs also set the schedule's length) and the others'
// midpoint targets (dashed).
std::string DrawOscillatorParameters(const FigureRow& row, const FigureInputs& in, std::string*) {
  const std::vector<std::string>& ids = row.series[0];
  const auto runs = OkRuns(in.jobs, ids[0]);
  std::ostringstream est;
  int blocks = 0;
  std::vector<std::string> titles;
  for (const std::string& id : ids) {
    const bool midpoint = id != ids[0];
    for (const Job* j : OkRuns(in.jobs, id)) {
      const auto points = OscillatorEstimates(Experiments()[ExperimentIndex(id)], *j->result);
      if (points.empty()) continue;
      est << "# " << id << " seed " << j->seed << "\n";
      for (const ParameterEstimate& p : points) {
        est << FormatNumber(p.t) << ',' << FormatNumber(p.omega2) << ',' << FormatNumber(p.gamma)
            << '\n';
      }
      est << "\n\n";
      titles.push_back(std::string(midpoint ? "midpoint" : "forward") + " seed " +
                       std::to_string(j->seed));
      ++blocks;
    }
  }
  if (blocks == 0) return "";
  WriteFile(in.out / "figures/fig3_estimates.csv", est.str());
  std::ostringstream sched;
  double t_end = 0;
  for (const Job* j : runs) t_end = std::max(t_end, j->result->rows().back().t);
  for (int k = 0; k * 0.05 <= t_end + 1e-9; ++k) {
    const double t = k * 0.05;
    sched << FormatNumber(t) << ',' << FormatNumber(OscillatorOmega2(t)) << ','
          << FormatNumber(OscillatorGamma(t)) << '\n';
  }
  WriteFile(in.out / "figures/fig3_schedule.csv", sched.str());
  std::ostringstream gp;
  gp << GpHeader("figures/" + row.name + ".png", 1000, 700) << "set multiplot layout 2,1 title "
     << GpQuote(
            "Oscillator: true parameters and online estimates (points: forward, "
            "dashed: midpoint)")
     << " noenhanced\n";
  for (int panel = 0; panel < 2; ++panel) {
    const int col = panel == 0 ? 2 : 3;
    gp << "set ylabel " << GpQuote(panel == 0 ? "{/Symbol w}^2" : "{/Symbol g}") << "\n"
       << (panel == 1 ? "set xlabel 't (s)'\n" : "")
       << "plot 'figures/fig3_schedule.csv' using 1:" << col
       << " with lines lw 2.5 lc 'black' title 'true'";
    for (int b = 0; b < blocks; ++b) {
      const bool midpoint = titles[b].rfind("midpoint", 0) == 0;
      gp << ", \\\n     'figures/fig3_estimates.csv' index " << b << " using 1:" << col
         << (midpoint ? " with lines dt 2 lw 1.5" : " with linespoints pt 7 ps 0.5") << " title "
         << GpQuote(titles[b]);
    }
    gp << "\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

// Fig 8's reference lines: the published anchors and the best achievable mean return, as
// plotted lines, not arrows: they count in the panel's autoscale and are clipped to it.
std::string PendulumV1Anchors() {
  std::string anchors;
  for (const Anchor& anchor : kPendulumAnchors) {
    const bool first = &anchor == kPendulumAnchors;
    anchors += ", \\\n     " + Fixed(anchor.mean, 0) + " with lines dt " + (first ? "2" : "4") +
               " lw 1.5 lc '" + (first ? "gray30" : "gray55") + "' title " +
               GpQuote(std::string(anchor.algorithm) + " " + Fixed(anchor.mean, 0) + " ± " +
                       Fixed(anchor.std, 0) + " (20,000 steps)");
  }
  // The best achievable mean return (dynamic programming on a fine grid, random starts):
  // what the learned policies and planners are measured against.
  anchors += ", \\\n     " + Fixed(kPendulumV1Best, 0) +
             " with lines dt 3 lw 1.5 lc 'black' title " +
             GpQuote("best achievable " + Fixed(kPendulumV1Best, 0) + " (dynamic programming)");
  return anchors;
}

// Fig 8: Pendulum-v1 return per episode against cumulative environment steps, mean ± std
// over seeds, with the published anchors as reference lines. The planning agents above,
// the others (DQN) below (its returns are ten times lower and would flatten the others on one
// axis).
std::string DrawPendulumV1Learning(const FigureRow& row, const FigureInputs& in,
                                   std::string* caption) {
  std::ostringstream data;
  std::vector<std::string> panel_plots(2);
  int blocks = 0;
  for (const size_t i : ExperimentsIn(in.jobs)) {
    const Experiment& e = Experiments()[i];
    if (e.env != row.env) continue;
    const auto runs = OkRuns(in.jobs, e.id);
    if (runs.empty()) continue;
    const size_t n = runs[0]->result->episodes.size();
    data << "# " << e.id << "\n";
    for (size_t k = 0; k < n; ++k) {
      std::vector<double> v;
      for (const Job* j : runs) {
        if (j->result->episodes.size() > k) {
          v.push_back(j->result->episodes[k].summary["return"].get<double>());
        }
      }
      const Stats st = Summarize(v);
      data << runs[0]->result->episodes[k].summary["env_steps"].get<int64_t>() << ','
           << FormatNumber(st.mean) << ',' << FormatNumber(st.std) << '\n';
    }
    data << "\n\n";
    std::string& plot = panel_plots[FindAgent(e.agent).plans ? 0 : 1];
    plot += (plot.empty() ? "" : ", \\\n     ") +
            std::string("'figures/fig8_learning.csv' index ") + std::to_string(blocks) +
            " using 1:2:3 with yerrorlines lw 1.5 pt 7 ps 0.6 title " + GpQuote(e.title);
    ++blocks;
  }
  if (blocks == 0) return "";
  WriteFile(in.out / "figures/fig8_learning.csv", data.str());
  const int panels = (panel_plots[0].empty() ? 0 : 1) + (panel_plots[1].empty() ? 0 : 1);
  if (panels > 1) *caption += ", in the top panel: DQN's returns, below, lie far under them";
  std::ostringstream gp;
  gp << GpHeader("figures/" + row.name + ".png", 1100, panels > 1 ? 850 : 550)
     << "set multiplot layout " << panels
     << ",1 title 'Pendulum-v1: return per episode, mean ± std over seeds' noenhanced\n"
     << "set lmargin at screen 0.08\nset rmargin at screen 0.72\n"
     << "set ylabel 'episode return'\nset offsets graph 0.02, graph 0.02, 0, 0\n";
  // Drawn in the planning agents' panel only (DQN's returns lie far below them), or in DQN's
  // when it is the only one.
  const std::string anchors = PendulumV1Anchors();
  int drawn = 0;
  for (const std::string& plot : panel_plots) {
    if (plot.empty()) continue;
    if (++drawn == panels) gp << "set xlabel 'environment steps'\n";
    gp << "plot " << plot << (drawn == 1 ? anchors : "") << "\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

// Fig 9: the cart-pole's |wrap(θ − π)| and x over time, first seed, every episode of each
// experiment.
std::string DrawCartpole(const FigureRow& row, const FigureInputs& in, std::string* caption) {
  std::ostringstream lines_th, lines_x;
  int curves = 0;
  constexpr double kTrack = 2.4;  // m, the success test's |x| bound
  std::string off_track;
  for (const std::string& id : row.series[0]) {
    const auto runs = OkRuns(in.jobs, id);
    if (runs.empty()) continue;
    const Job* j = runs[0];
    const Experiment& e = Experiments()[j->experiment];
    const size_t n = j->result->episodes.size();
    for (size_t k = 0; k < n; ++k) {
      const std::string file =
          j->dir + "/" + TrajectoryFile(static_cast<int>(k + 1), static_cast<int>(n));
      const std::string title = n > 1 ? e.title + ", episode " + std::to_string(k + 1) : e.title;
      const std::string sep = curves ? ", \\\n     " : "";
      lines_th << sep << GpQuote(file) << " every ::1 using 1:(abs(wrap($4 - pi))) with lines "
               << "lw 1.3 title " << GpQuote(title);
      lines_x << sep << GpQuote(file) << " every ::1 using 1:2 with lines lw 1.3 title "
              << GpQuote(title);
      ++curves;
      // The environment does not end an episode at the track's ends (it fails the success
      // test instead), so a curve beyond ±2.4 m needs a word.
      double lo = 0, hi = 0;
      for (const RunRow& r : j->result->episodes[k].rows) {
        lo = std::min(lo, r.x(0));
        hi = std::max(hi, r.x(0));
      }
      if (lo < -kTrack || hi > kTrack) {
        off_track += (off_track.empty() ? "" : "; ") + title + ": x from " + Fixed(lo, 1) + " to " +
                     Fixed(hi, 1) + " m";
      }
    }
  }
  if (curves == 0) return "";
  if (!off_track.empty()) {
    *caption +=
        ". Past the track's ends (the environment does not end an episode there; success "
        "looks at the last 100 states only): " +
        off_track;
  }
  std::ostringstream gp;
  gp << GpHeader("figures/" + row.name + ".png", 1100, 800)
     << "set multiplot layout 2,1 title 'Cart-pole swing-up, first seed' noenhanced\n"
     << "wrap(a) = a - 2*pi*floor((a + pi)/(2*pi))\n"
     << "set lmargin at screen 0.07\nset rmargin at screen 0.70\n"
     << "set ylabel '|wrap({/Symbol q} - {/Symbol p})| (rad)'\nset yrange [0:3.3]\n"
     << "set arrow 1 from graph 0, first 0.3 to graph 1, first 0.3 nohead dt 2 lc 'gray'\n"
     << "plot " << lines_th.str() << "\n"
     << "unset arrow 1\nset yrange [*:*]\nset ylabel 'x (m)'\nset xlabel 't (s)'\n"
     // Plotted, not arrows: the track's ends count in the autoscale and stay in the frame.
     << "plot " << lines_x.str() << ", \\\n     2.4 with lines dt 2 lc 'gray' notitle, "
     << "-2.4 with lines dt 2 lc 'gray' notitle\nunset multiplot\n";
  return gp.str();
}

// The report's figures, in the report's order. A new figure is a row here (with a drawing
// function above, or one of theirs reused).
const std::vector<FigureRow>& FigureTable() {
  static const std::vector<FigureRow> rows = {
      {"fig5_pendulum_online",
       "Pendulum swing-up, online SINDy-RL (noisy observations, sigma = 0.01)",
       {{"pendulum-sindy"}},
       "",
       DrawPendulumAngle},
      {"fig6_pendulum_offline",
       "Pendulum swing-up, SINDy fitted once offline (noise-free)",
       {{"pendulum-sindy-offline"}},
       "",
       DrawPendulumAngle},
      // The planning agents above, the DQN baselines below (their swings would flatten the
      // others' curves on one axis).
      {"fig7_oscillator_tracking",
       "Oscillator tracking (first seed): p(t) against p_ref(t)",
       {{"oscillator-sindy", "oscillator-nn", "oscillator-ls", "oscillator-oracle",
         "oscillator-zero"},
        {"oscillator-dqn", "oscillator-dqn-ref", "oscillator-dqn-ref-trained"}},
       "",
       DrawOscillatorTracking},
      {"fig3_parameters",
       "Oscillator parameters: the true schedule and SINDy-RL's online estimates, each at the "
       "time its fit became available (points: forward differences; dashed: midpoint)",
       {{"oscillator-sindy", "oscillator-sindy-midpoint"}},
       "",
       DrawOscillatorParameters},
      {"fig8_pendulum_v1_learning",
       "Pendulum-v1: return per episode (mean ± std over seeds) against cumulative "
       "environment steps; dashed: SAC and TD3 after 20,000 steps (rl-baselines3-zoo); "
       "dotted black: the best achievable mean return (dynamic programming)",
       {},
       names::kGymPendulum,
       DrawPendulumV1Learning},
      // SINDy-RL, every episode, beside the oracle and the zero action.
      {"fig9_cartpole",
       "Cart-pole swing-up, first seed: pole angle from upright and cart position over each "
       "episode; dashed: the success band (0.3 rad) and the track's ends (±2.4 m)",
       {{"cartpole-sindy", "cartpole-oracle", "cartpole-zero"}},
       "",
       DrawCartpole},
  };
  return rows;
}

// Writes figures/<name>.gp and runs gnuplot on it; false (and a warning) when gnuplot fails.
bool RunGnuplot(const fs::path& out, const std::string& name, const std::string& script,
                std::vector<std::string>* warnings) {
  const fs::path gp = out / "figures" / (name + ".gp");
  WriteFile(gp, script);
  const std::string cmd = "cd " + ShellQuote(out.string()) + " && gnuplot " +
                          ShellQuote("figures/" + name + ".gp") + " 1>&2";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    warnings->push_back("gnuplot failed on figures/" + name + ".gp (status " + std::to_string(rc) +
                        "); is gnuplot-nox installed?");
    return false;
  }
  return true;
}

}  // namespace

std::vector<Figure> MakeFigures(const fs::path& out, const std::vector<Job>& jobs,
                                std::vector<std::string>* warnings) {
  fs::create_directories(out / "figures");
  // Every figure's data and script first, then gnuplot on each (a drawing that throws leaves
  // no figure drawn).
  struct Script {
    const FigureRow* row;
    std::string text, caption;
  };
  std::vector<Script> scripts;
  const FigureInputs in{out, jobs};
  for (const FigureRow& row : FigureTable()) {
    std::string caption = row.caption;
    std::string text = row.draw(row, in, &caption);
    if (!text.empty()) scripts.push_back({&row, std::move(text), std::move(caption)});
  }
  std::vector<Figure> figures;
  for (const Script& s : scripts) {
    if (RunGnuplot(out, s.row->name, s.text, warnings)) {
      figures.push_back({s.row->name + ".png", s.caption});
    }
  }
  return figures;
}

}  // namespace sindyrl
