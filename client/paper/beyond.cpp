#include "paper/beyond.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "agents.hpp"
#include "names.hpp"
#include "paper/report.hpp"
#include "paper/stats.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

std::vector<size_t> OfEnv(const std::vector<Job>& jobs, const std::string& env) {
  std::vector<size_t> out;
  for (size_t i : ExperimentsIn(jobs)) {
    if (Experiments()[i].env == env) out.push_back(i);
  }
  return out;
}

// The runs' episode returns, per episode (index e − 1), over the seeds that completed.
std::vector<std::vector<double>> ReturnsByEpisode(const std::vector<const Job*>& runs) {
  std::vector<std::vector<double>> out;
  for (const Job* j : runs) {
    if (!j->result) continue;
    const auto& eps = j->result->episodes;
    if (out.size() < eps.size()) out.resize(eps.size());
    for (size_t e = 0; e < eps.size(); ++e) {
      if (eps[e].summary.contains("return")) {
        out[e].push_back(eps[e].summary["return"].get<double>());
      }
    }
  }
  return out;
}

// Three significant digits below 100 ms (a zero-action run takes a few), whole ms above.
std::string Milliseconds(double seconds) {
  const double ms = seconds * 1000.0;
  if (!std::isfinite(ms)) return "—";
  if (ms >= 100.0) return Count(std::llround(ms));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", ms);
  return buf;
}

std::string MeanStd(const std::vector<double>& v, int digits) {
  const Stats s = Summarize(v);
  if (!s.n) return "—";
  return Fixed(s.mean, digits) + " ± " + Fixed(s.std, digits);
}

// The section's opening: how the runs are made and the published anchors.
void PendulumV1Intro(size_t episodes, int64_t per_episode, std::ostream& md) {
  md << "### Pendulum-v1 (Gymnasium): learning across episodes\n\n"
     << "Each run is one session for " << episodes << " episodes of " << per_episode
     << " steps: the buffer and the model carry over, and each episode starts from its own "
        "seeded draw (θ ~ U(−π, π), θ̇ ~ U(−1, 1)). The return is the sum of Gymnasium's "
     << per_episode
     << " rewards; mean ± sample standard deviation over seeds. The published anchors are "
        "rl-baselines3-zoo's benchmark table for Pendulum-v1 "
        "(https://github.com/DLR-RM/rl-baselines3-zoo/blob/master/benchmark.md): ";
  for (size_t a = 0; a < std::size(kPendulumAnchors); ++a) {
    md << (a ? " and " : "") << kPendulumAnchors[a].algorithm << " "
       << Fixed(kPendulumAnchors[a].mean, 0) << " ± " << Fixed(kPendulumAnchors[a].std, 0);
  }
  md << " after " << Count(kAnchorSteps) << " environment steps, "
     << (per_episode * episodes > 0 ? Fixed(static_cast<double>(kAnchorSteps) /
                                                static_cast<double>(per_episode * episodes),
                                            0) +
                                          "× the steps of these episodes"
                                    : std::string("—"))
     << " (figure 8 draws them as reference lines).\n\n";
}

// Mean ± std of each experiment's return per episode over seeds, and over episodes 2–5.
void PendulumV1Returns(const std::vector<Job>& jobs, const std::vector<size_t>& ids,
                       size_t episodes, int64_t per_episode, std::ostream& md) {
  const auto& ex = Experiments();
  md << "| agent | experiment |";
  for (size_t e = 1; e <= episodes; ++e) md << " ep. " << e << " |";
  md << " ep. 2–5 |\n|---|---|";
  for (size_t e = 1; e <= episodes; ++e) md << "---|";
  md << "---|\n| environment steps at the episode's end | |";
  for (size_t e = 1; e <= episodes; ++e) {
    md << " " << Count(per_episode * static_cast<int64_t>(e)) << " |";
  }
  md << " |\n";
  for (size_t i : ids) {
    const auto runs = JobsOf(jobs, static_cast<int>(i));
    const auto returns = ReturnsByEpisode(runs);
    md << "| " << ex[i].title << " | `" << ex[i].id << "` |";
    for (size_t e = 0; e < episodes; ++e) {
      md << " " << (e < returns.size() ? MeanStd(returns[e], 0) : "—") << " |";
    }
    std::vector<double> later;
    for (const Job* j : runs) {
      if (j->result && j->result->episodes.size() >= 2)
        later.push_back(MeanReturn(*j->result, 2, 5));
    }
    md << " " << MeanStd(later, 1) << " |\n";
  }
}

// SINDy-RL's returns per seed and episode.
void PendulumV1PerSeed(const std::vector<Job>& jobs, const std::vector<size_t>& ids,
                       size_t episodes, std::ostream& md) {
  const auto& ex = Experiments();
  md << "\nPer seed (SINDy-RL):\n\n| experiment | seed |";
  for (size_t e = 1; e <= episodes; ++e) md << " ep. " << e << " |";
  md << " ep. 2–5 |\n|---|---|";
  for (size_t e = 1; e <= episodes; ++e) md << "---|";
  md << "---|\n";
  for (size_t i : ids) {
    if (ex[i].agent != names::kSindy) continue;
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      md << "| `" << ex[i].id << "` | " << j->seed << " |";
      if (!j->result) {
        md << " failed |\n";
        continue;
      }
      for (size_t e = 0; e < episodes; ++e) {
        md << " "
           << (e < j->result->episodes.size()
                   ? Fixed(j->result->episodes[e].summary["return"].get<double>(), 0)
                   : "—")
           << " |";
      }
      md << " " << Fixed(MeanReturn(*j->result, 2, 5), 1) << " |\n";
    }
  }
}

// The targets for SINDy-RL with CEM.
void PendulumV1Targets(const std::vector<Job>& jobs, std::ostream& md) {
  const int cem = ExperimentIndex("gym-pendulum-sindy-cem");
  if (cem >= 0) {
    std::vector<double> later;
    int first_ok = 0, n = 0;
    for (const Job* j : JobsOf(jobs, cem)) {
      if (!j->result) continue;
      ++n;
      if (j->result->episodes[0].summary["return"].get<double>() >= -400) ++first_ok;
      if (j->result->episodes.size() >= 2) later.push_back(MeanReturn(*j->result, 2, 5));
    }
    if (n) {
      const Stats s = Summarize(later);
      md << "\nTargets for SINDy-RL with CEM: mean return over episodes 2–5 ≥ −160: "
         << Fixed(s.mean, 1) << " (" << (s.n && s.mean >= -160 ? "met" : "not met")
         << "); episode 1 ≥ −400: " << first_ok << " of " << n << " seeds.\n";
    }
  }
}

void PendulumV1(const std::vector<Job>& jobs, std::ostream& md) {
  const std::vector<size_t> ids = OfEnv(jobs, names::kGymPendulum);
  if (ids.empty()) return;
  size_t episodes = 0;
  int64_t per_episode = 0;
  for (size_t i : ids) {
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      if (!j->result) continue;
      episodes = std::max(episodes, j->result->episodes.size());
      per_episode = j->result->summary["steps"].get<int64_t>();
    }
  }
  PendulumV1Intro(episodes, per_episode, md);
  PendulumV1Returns(jobs, ids, episodes, per_episode, md);
  PendulumV1PerSeed(jobs, ids, episodes, md);
  PendulumV1Targets(jobs, md);
}

// "yes (ep. 2)" or "no".
std::string SuccessCell(const RunResult& r) {
  for (size_t e = 0; e < r.episodes.size(); ++e) {
    if (r.episodes[e].summary.value("success", false)) {
      return r.episodes.size() > 1 ? "yes (ep. " + std::to_string(e + 1) + ")" : "yes";
    }
  }
  return "no";
}

void Cartpole(const std::vector<Job>& jobs, std::ostream& md) {
  const std::vector<size_t> ids = OfEnv(jobs, names::kCartpole);
  if (ids.empty()) return;
  const auto& ex = Experiments();
  md << "\n### Cart-pole swing-up (PILCO's)\n\n"
     << "Success: every one of an episode's last 100 true states has |wrap(θ − π)| < 0.3 and "
        "|x| < 2.4. \"Stays upright from\": the environment steps until it first stays upright "
        "to the end of a successful episode (every step counted: exploration, earlier "
        "episodes). The return sums −ℓ over an episode's 400 steps. Each session runs its "
        "episodes one after another, the model carried over. The ensemble row plans with the "
        "median of 20 members.\n\n"
     << "| seed | agent | success | stays upright from (environment steps) | return per "
        "episode |\n|---|---|---|---|---|\n";
  int seeds = 0;
  for (size_t i : ids)
    seeds = std::max(seeds, static_cast<int>(JobsOf(jobs, static_cast<int>(i)).size()));
  for (int s = 0; s < seeds; ++s) {
    for (size_t i : ids) {
      const auto runs = JobsOf(jobs, static_cast<int>(i));
      if (s >= static_cast<int>(runs.size())) continue;
      const Job* j = runs[static_cast<size_t>(s)];
      md << "| " << j->seed << " | " << ex[i].title << " (`" << ex[i].id << "`) | ";
      if (!j->result) {
        md << "failed | | |\n";
        continue;
      }
      const int64_t up = StepsUntilUpright(*j->result);
      std::string returns;
      for (const auto& e : j->result->episodes) {
        returns += (returns.empty() ? "" : ", ") + Fixed(e.summary["return"].get<double>(), 0);
      }
      md << SuccessCell(*j->result) << " | " << (up >= 0 ? Count(up) : "—") << " | " << returns
         << " |\n";
    }
  }
  for (size_t i : ids) {
    if (ex[i].agent != names::kSindy) continue;
    int within = 0, pilco = 0, n = 0;
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      if (!j->result) continue;
      ++n;
      const int64_t up = StepsUntilUpright(*j->result);
      if (up >= 0 && up <= kCartpoleStepBudget) ++within;
      if (up >= 0 && up <= kCartpolePilcoSteps) ++pilco;
    }
    md << "\n`" << ex[i].id << "` swings up and stays up within its first "
       << Count(kCartpoleStepBudget) << " environment steps in " << within << " of " << n
       << " seeds (target: at least 4 of 5), within " << kCartpolePilcoSteps
       << " (PILCO's ~17.5 s) in " << pilco << ".\n";
  }
  for (const char* id : {"cartpole-sindy", "cartpole-sindy-midpoint"}) {
    const int k = ExperimentIndex(id);
    if (k < 0 || JobsOf(jobs, k).empty()) continue;
    md << "\n";
    WriteFinalEquations(
        JobsOf(jobs, k),
        std::string("Final equations of <code>") + id + "</code> (after its last episode)", md);
  }
}

}  // namespace

std::vector<double> MsPerEnvStep(const std::vector<const Job*>& runs) {
  std::vector<double> ms;
  for (const Job* j : runs) {
    if (!j->result) continue;
    const double steps =
        static_cast<double>(j->result->episodes.back().summary["env_steps"].get<int64_t>());
    if (steps > 0) ms.push_back(1000.0 * j->result->summary["wall_seconds"].get<double>() / steps);
  }
  return ms;
}

double MeanReturn(const RunResult& r, size_t first, size_t last) {
  double sum = 0;
  int n = 0;
  for (size_t e = first; e <= last && e <= r.episodes.size(); ++e) {
    sum += r.episodes[e - 1].summary["return"].get<double>();
    ++n;
  }
  return n ? sum / n : NAN;
}

RunCost CostOf(const Job& job) {
  RunCost c;
  if (!job.result) return c;
  const RunResult& r = *job.result;
  c.env_steps = r.episodes.back().summary["env_steps"].get<int64_t>();
  c.refits = r.summary["model_version"].get<int64_t>();
  if (r.summary.contains("agent_report") && r.summary["agent_report"].contains("gradient_steps")) {
    c.gradient_steps = r.summary["agent_report"]["gradient_steps"].get<int64_t>();
  }
  c.wall_seconds = r.summary["wall_seconds"].get<double>();
  return c;
}

int64_t StepsUntilUpright(const RunResult& result) {
  for (const EpisodeResult& e : result.episodes) {
    if (!e.summary.value("success", false)) continue;
    const int64_t steps = static_cast<int64_t>(e.rows.size()) - 1;
    return e.summary["env_steps"].get<int64_t>() - steps +
           e.summary["upright_from_step"].get<int64_t>();
  }
  return -1;
}

void WriteBeyondTheStudy(const std::vector<Job>& jobs, std::ostream& md) {
  if (OfEnv(jobs, names::kGymPendulum).empty() && OfEnv(jobs, names::kCartpole).empty()) return;
  md << "\n## Beyond the study\n\n"
     << "The study's claim is sample efficiency, and its second extension is harder control "
        "problems. These experiments measure both where the field compares: Gymnasium's "
        "Pendulum-v1, learned across episodes, against published RL returns, and PILCO's "
        "cart-pole swing-up (environments: `docs/environments.md`; settings and how they were "
        "chosen on seeds 100–109: `docs/experiments.md`).\n\n";
  PendulumV1(jobs, md);
  Cartpole(jobs, md);
}

std::string BeyondHeadline(const std::vector<Job>& jobs) {
  std::string out;
  const int cem = ExperimentIndex("gym-pendulum-sindy-cem");
  if (cem >= 0) {
    std::vector<double> later;
    int64_t per_episode = 0;
    for (const Job* j : JobsOf(jobs, cem)) {
      if (j->result && j->result->episodes.size() >= 2) {
        later.push_back(MeanReturn(*j->result, 2, 5));
        per_episode = j->result->summary["steps"].get<int64_t>();
      }
    }
    if (!later.empty()) {
      out += "Pendulum-v1, SINDy-RL with CEM: mean return over episodes 2–5 (" +
             Count(2 * per_episode) + "–" + Count(5 * per_episode) + " environment steps) " +
             MeanStd(later, 1) + "; SAC " + Fixed(kPendulumAnchors[0].mean, 0) + " after " +
             Count(kAnchorSteps);
    }
  }
  for (const char* id : {"cartpole-sindy-midpoint", "cartpole-sindy"}) {
    const int k = ExperimentIndex(id);
    int within = 0, n = 0;
    for (const Job* j : k >= 0 ? JobsOf(jobs, k) : std::vector<const Job*>{}) {
      if (!j->result) continue;
      ++n;
      const int64_t up = StepsUntilUpright(*j->result);
      within += up >= 0 && up <= kCartpoleStepBudget;
    }
    if (!n) continue;
    out += (out.empty() ? "" : "; ") + std::string("cart-pole, `") + id +
           "`: up and staying up within " + Count(kCartpoleStepBudget) + " environment steps in " +
           std::to_string(within) + " of " + std::to_string(n) + " seeds";
    break;  // the best setting's row when it ran
  }
  return out;
}

std::string CostsHeadline(const std::vector<Job>& jobs) {
  int64_t steps = 0;
  double wall = 0;
  int runs = 0;
  for (const Job& j : jobs) {
    if (!j.result) continue;
    const RunCost c = CostOf(j);
    steps += c.env_steps;
    wall += c.wall_seconds;
    ++runs;
  }
  return Count(runs) + " runs, " + Count(steps) + " environment steps, " + Fixed(wall, 0) +
         " s of run time";
}

void WriteCosts(const std::vector<Job>& jobs, std::ostream& md) {
  const auto& ex = Experiments();
  md << "\n## What each experiment cost\n\n"
     << "Per run, mean over seeds: environment steps (offline data and training episodes "
        "included), refits (model versions the session published; DQN: gradient steps), and "
        "wall time of the run (its share of a machine shared with the other runs of the "
        "paper, and possibly with other work).\n\n"
     << "| experiment | runs | environment steps | refits | wall time per run (ms) | wall time, "
        "all runs (s) |\n|---|---|---|---|---|---|\n";
  for (size_t i : ExperimentsIn(jobs)) {
    int n = 0;
    double steps = 0, refits = 0, grads = 0, wall = 0;
    bool dqn = false;
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      if (!j->result) continue;
      const RunCost c = CostOf(*j);
      ++n;
      steps += static_cast<double>(c.env_steps);
      refits += static_cast<double>(c.refits);
      if (c.gradient_steps >= 0) {
        dqn = true;
        grads += static_cast<double>(c.gradient_steps);
      }
      wall += c.wall_seconds;
    }
    md << "| `" << ex[i].id << "` | " << n << " | ";
    if (!n) {
      md << "— | — | — | — |\n";
      continue;
    }
    const Agent& agent = FindAgent(ex[i].agent);
    md << Count(std::llround(steps / n)) << " | ";
    if (dqn) {
      md << "— (" << Count(std::llround(grads / n)) << " gradient steps)";
    } else if (agent.driver == Agent::Driver::kSession) {
      md << Count(std::llround(refits / n));
    } else {
      md << "—";
    }
    md << " | " << Milliseconds(wall / n) << " | " << Fixed(wall, 1) << " |\n";
  }
}

}  // namespace sindyrl
