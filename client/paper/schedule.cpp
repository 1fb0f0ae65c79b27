#include "paper/schedule.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <stdexcept>
#include <thread>

#include "agents.hpp"
#include "envs.hpp"
#include "names.hpp"

namespace sindyrl {

namespace fs = std::filesystem;

namespace {

std::string RunDir(const Experiment& e, uint64_t seed) {
  return "runs/" + e.id + "-seed" + std::to_string(seed);
}

std::string Fixed1(double v, int digits) {
  if (!std::isfinite(v)) return "—";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// The progress board's closing words for a run.
std::string Outcome(const nlohmann::ordered_json& s) {
  if (s.contains("tracking_mse") && s["tracking_mse"].is_number()) {
    return "tracking MSE " + Fixed1(s["tracking_mse"].get<double>(), 4);
  }
  if (s.contains("success")) {
    return std::string(s["success"].get<bool>() ? "success" : "no success") +
           ", upright from step " +
           (s["upright_from_step"].is_null() ? std::string("—")
                                             : std::to_string(s["upright_from_step"].get<int>()));
  }
  if (s.contains("return")) return "return " + Fixed1(s["return"].get<double>(), 1);
  return "";
}

// Rollout row-steps a run plans, roughly: steps × the planner kind's plan budget (population ×
// horizon × iterations for CEM), a network's row costing about 30 sparse ones; DQN and the zero
// action plan nothing.
double EstimatedWork(const Experiment& e, const PaperOptions& options) {
  const auto env = MakeEnvironment(e.env);
  const Agent& agent = FindAgent(e.agent);
  const double steps = static_cast<double>(options.steps.value_or(env->episode_steps())) *
                       (e.episodes + agent.training_episodes);
  if (!agent.plans) return steps;
  const PlannerOptions p = AgentPlannerOptions(*env, e.planner, 0);
  // An uncertainty mode rolls every candidate out once per particle or member (20 by default).
  const double copies = e.Setting("planner.uncertainty").is_null() ? 1.0 : 20.0;
  // The planner kind's plan budget (the daemon's, budget.cpp), with nx + nu taken as 10.
  const double rows = static_cast<double>(PlannerKindOf(p.kind).plan_budget(p, 5, 5)) * copies;
  return steps * rows * (e.agent == names::kNn ? 30.0 : 1.0);
}

}  // namespace

std::vector<Job> PlanJobs(const PaperOptions& options) {
  std::vector<Job> jobs;
  const auto& ex = Experiments();
  for (int i : SelectExperiments(options.only, options.skip)) {
    for (int s = 0; s < options.seeds; ++s) {
      Job j;
      j.experiment = i;
      j.seed = static_cast<uint64_t>(s);
      j.dir = RunDir(ex[i], j.seed);
      jobs.push_back(std::move(j));
    }
  }
  return jobs;
}

void RunJobs(const PaperOptions& options, const fs::path& root, int jobs_at_once,
             ProgressBoard* board_ptr, std::vector<Job>* jobs_ptr) {
  std::vector<Job>& jobs = *jobs_ptr;
  ProgressBoard& board = *board_ptr;
  const auto& ex = Experiments();
  board.Log("paper: " + std::to_string(jobs.size()) + " runs, " + std::to_string(jobs_at_once) +
            " at a time, daemon " + options.server + ", output " + root.string());
  // Longest first, so no long run starts last while the other workers have nothing left; the
  // order changes no result (every run is its own session, deterministic).
  std::vector<size_t> order(jobs.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return EstimatedWork(ex[jobs[a].experiment], options) >
           EstimatedWork(ex[jobs[b].experiment], options);
  });
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t n = next++; n < jobs.size(); n = next++) {
      Job& job = jobs[order[n]];
      const Experiment& e = ex[job.experiment];
      RunOptions ro;
      ro.env = e.env;
      ro.agent = e.agent;
      ro.seed = job.seed;
      ro.noise = e.noise;
      ro.steps = options.steps;
      ro.episodes = e.episodes;
      ro.planner = e.planner;
      ro.overrides = e.overrides;
      ro.offline_transitions = e.offline;
      ro.server = options.server;
      ro.record_models = true;
      const int slot =
          board.Begin(e.id + " seed " + std::to_string(job.seed),
                      options.steps.value_or(MakeEnvironment(e.env)->episode_steps()) * e.episodes);
      ro.progress = [&board, slot](int done, int) { board.Update(slot, done); };
      try {
        RunResult r = RunAgent(ro);
        WriteRunFiles(r, (root / job.dir).string());
        const std::string outcome = Outcome(r.summary);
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
}

std::vector<const Job*> JobsOf(const std::vector<Job>& jobs, int experiment) {
  std::vector<const Job*> out;
  for (const Job& j : jobs) {
    if (j.experiment == experiment) out.push_back(&j);
  }
  return out;
}

std::vector<size_t> ExperimentsIn(const std::vector<Job>& jobs) {
  std::vector<size_t> out;
  for (const Job& j : jobs) {
    const size_t e = static_cast<size_t>(j.experiment);
    if (out.empty() || out.back() != e) out.push_back(e);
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

void WriteFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p);
  out << text;
  if (!out) throw std::runtime_error("cannot write '" + p.string() + "'");
}

}  // namespace sindyrl
