#include "paper/figures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "agents.hpp"
#include "envs.hpp"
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

}  // namespace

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

  // Fig 3: the true ω²(t), γ(t) with SINDy-RL's online estimates over them: the study's
  // forward differences (points) and the midpoint target (dashed), when both ran.
  {
    const auto runs = ok_runs("oscillator-sindy");
    std::ostringstream est;
    int blocks = 0;
    std::vector<std::string> titles;
    for (const char* id : {"oscillator-sindy", "oscillator-sindy-midpoint"}) {
      const bool midpoint = std::string(id) != "oscillator-sindy";
      for (const Job* j : ok_runs(id)) {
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
    if (blocks > 0) {
      WriteFile(out / "figures/fig3_estimates.csv", est.str());
      std::ostringstream sched;
      double t_end = 0;
      for (const Job* j : runs) t_end = std::max(t_end, j->result->rows().back().t);
      for (int k = 0; k * 0.05 <= t_end + 1e-9; ++k) {
        const double t = k * 0.05;
        sched << FormatNumber(t) << ',' << FormatNumber(OscillatorOmega2(t)) << ','
              << FormatNumber(OscillatorGamma(t)) << '\n';
      }
      WriteFile(out / "figures/fig3_schedule.csv", sched.str());
      const std::string caption =
          "Oscillator parameters: the true schedule and SINDy-RL's online estimates, each at the "
          "time its fit became available (points: forward differences; dashed: midpoint)";
      std::ostringstream gp;
      gp << GpHeader("figures/fig3_parameters.png", 1000, 700) << "set multiplot layout 2,1 title "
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
             << (midpoint ? " with lines dt 2 lw 1.5" : " with linespoints pt 7 ps 0.5")
             << " title " << GpQuote(titles[b]);
        }
        gp << "\n";
      }
      gp << "unset multiplot\n";
      scripts.push_back({"fig3_parameters", gp.str(), caption});
    }
  }

  // Fig 8: Pendulum-v1 return per episode against cumulative environment steps, mean ± std
  // over seeds, with the published anchors as reference lines. The planning agents above,
  // DQN below (its returns are ten times lower and would flatten the others on one axis).
  {
    std::ostringstream data;
    std::vector<std::string> panel_plots(2);
    int blocks = 0;
    for (const size_t i : ExperimentsIn(jobs)) {
      const Experiment& e = Experiments()[i];
      if (e.env != "gym-pendulum") continue;
      const auto runs = ok_runs(e.id);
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
    if (blocks > 0) {
      WriteFile(out / "figures/fig8_learning.csv", data.str());
      const int panels = (panel_plots[0].empty() ? 0 : 1) + (panel_plots[1].empty() ? 0 : 1);
      const std::string caption =
          "Pendulum-v1: return per episode (mean ± std over seeds) against cumulative "
          "environment steps; dashed: SAC and TD3 after 20,000 steps (rl-baselines3-zoo); "
          "dotted black: the best achievable mean return (dynamic programming)" +
          std::string(panels > 1 ? ", in the top panel: DQN's returns, below, lie far under them"
                                 : "");
      std::ostringstream gp;
      gp << GpHeader("figures/fig8_pendulum_v1_learning.png", 1100, panels > 1 ? 850 : 550)
         << "set multiplot layout " << panels
         << ",1 title 'Pendulum-v1: return per episode, mean ± std over seeds' noenhanced\n"
         << "set lmargin at screen 0.08\nset rmargin at screen 0.72\n"
         << "set ylabel 'episode return'\nset offsets graph 0.02, graph 0.02, 0, 0\n";
      // The anchors as plotted lines, not arrows: they count in the panel's autoscale and are
      // clipped to it. Drawn in the planning agents' panel only (DQN's returns lie far below
      // them), or in DQN's when it is the only one.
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
      int drawn = 0;
      for (const std::string& plot : panel_plots) {
        if (plot.empty()) continue;
        if (++drawn == panels) gp << "set xlabel 'environment steps'\n";
        gp << "plot " << plot << (drawn == 1 ? anchors : "") << "\n";
      }
      gp << "unset multiplot\n";
      scripts.push_back({"fig8_pendulum_v1_learning", gp.str(), caption});
    }
  }

  // Fig 9: the cart-pole's |wrap(θ − π)| and x over time, first seed, every episode of
  // SINDy-RL beside the oracle and the zero action.
  {
    std::ostringstream lines_th, lines_x;
    int curves = 0;
    constexpr double kTrack = 2.4;  // m, the success test's |x| bound
    std::string off_track;
    for (const char* id : {"cartpole-sindy", "cartpole-oracle", "cartpole-zero"}) {
      const auto runs = ok_runs(id);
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
        for (const RunRow& row : j->result->episodes[k].rows) {
          lo = std::min(lo, row.x(0));
          hi = std::max(hi, row.x(0));
        }
        if (lo < -kTrack || hi > kTrack) {
          off_track += (off_track.empty() ? "" : "; ") + title + ": x from " + Fixed(lo, 1) +
                       " to " + Fixed(hi, 1) + " m";
        }
      }
    }
    if (curves > 0) {
      const std::string caption =
          "Cart-pole swing-up, first seed: pole angle from upright and cart position over each "
          "episode; dashed: the success band (0.3 rad) and the track's ends (±2.4 m)" +
          (off_track.empty()
               ? std::string()
               : ". Past the track's ends (the environment does not end an episode there; success "
                 "looks at the last 100 states only): " +
                     off_track);
      std::ostringstream gp;
      gp << GpHeader("figures/fig9_cartpole.png", 1100, 800)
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
      scripts.push_back({"fig9_cartpole", gp.str(), caption});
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

}  // namespace sindyrl
