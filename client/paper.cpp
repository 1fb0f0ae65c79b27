#include "paper.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "http_client.hpp"
#include "paper_figures.hpp"
#include "paper_report.hpp"
#include "paper_schedule.hpp"
#include "progress.hpp"

namespace sindyrl {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Pendulum-v1 learning curves: episodes 1–10 (2,000 environment steps), one session.
constexpr int kLearningEpisodes = 10;
// Cart-pole: three episodes (1,200 steps) cover the target's first 1,000 environment steps.
constexpr int kCartpoleEpisodes = 3;

Experiment E(std::string id, std::string env, std::string agent, double noise, std::string title,
             int episodes = 1, std::optional<PlannerOptions::Kind> planner = std::nullopt) {
  Experiment e;
  e.id = std::move(id);
  e.env = std::move(env);
  e.agent = std::move(agent);
  e.noise = noise;
  e.title = std::move(title);
  e.episodes = episodes;
  e.planner = planner;
  return e;
}

}  // namespace

const std::vector<Experiment>& Experiments() {
  static const std::vector<Experiment> experiments = {
      E("pendulum-sindy", "pendulum", "sindy", 0.01, "SINDy-RL online"),
      E("pendulum-sindy-offline", "pendulum", "sindy-offline", 0.0, "SINDy offline"),
      E("oscillator-sindy", "oscillator", "sindy", 0.0, "SINDy-RL online"),
      E("oscillator-nn", "oscillator", "nn", 0.0, "NN model"),
      E("oscillator-dqn", "oscillator", "dqn", 0.0, "DQN (state), online"),
      E("oscillator-dqn-ref", "oscillator", "dqn-ref", 0.0, "DQN (state + reference), online"),
      E("oscillator-dqn-ref-trained", "oscillator", "dqn-ref-trained", 0.0,
        "DQN (state + reference), trained 5 episodes first, scored greedy"),
      E("oscillator-ls", "oscillator", "ls", 0.0, "LS (ridge α = 1e-4)"),
      E("oscillator-oracle", "oscillator", "oracle", 0.0, "oracle (true model; spec ≈ 0.010)"),
      E("oscillator-zero", "oscillator", "zero", 0.0, "zero action (spec 0.50)"),
      // Beyond the study: learning across episodes on Gymnasium's Pendulum-v1, and PILCO's
      // cart-pole swing-up (docs/experiments.md).
      E("gym-pendulum-sindy-rs", "gym-pendulum", "sindy", 0.0, "SINDy-RL, random shooting",
        kLearningEpisodes, PlannerOptions::Kind::kRandomShooting),
      E("gym-pendulum-sindy-cem", "gym-pendulum", "sindy", 0.0, "SINDy-RL, CEM", kLearningEpisodes,
        PlannerOptions::Kind::kCem),
      E("gym-pendulum-nn", "gym-pendulum", "nn", 0.0, "NN model", kLearningEpisodes),
      E("gym-pendulum-dqn", "gym-pendulum", "dqn", 0.0, "DQN", kLearningEpisodes),
      E("gym-pendulum-oracle", "gym-pendulum", "oracle", 0.0, "oracle (true model, CEM)",
        kLearningEpisodes),
      E("cartpole-sindy", "cartpole", "sindy", 0.0, "SINDy-RL", kCartpoleEpisodes),
      E("cartpole-oracle", "cartpole", "oracle", 0.0, "oracle (true model, same planner)"),
      E("cartpole-zero", "cartpole", "zero", 0.0, "zero action"),
  };
  return experiments;
}

std::vector<int> SelectExperiments(const std::vector<std::string>& only) {
  const auto& ex = Experiments();
  std::vector<bool> chosen(ex.size(), only.empty());
  for (const std::string& name : only) {
    const bool prefix = !name.empty() && name.back() == '*';
    const std::string stem = prefix ? name.substr(0, name.size() - 1) : name;
    bool found = false;
    for (size_t i = 0; i < ex.size(); ++i) {
      if (prefix ? ex[i].id.rfind(stem, 0) == 0 : ex[i].id == name) chosen[i] = found = true;
    }
    if (!found) {
      std::string known;
      for (const Experiment& e : ex) known += (known.empty() ? "" : ", ") + e.id;
      throw std::invalid_argument("no experiment '" + name + "'; the experiments are " + known);
    }
  }
  std::vector<int> out;
  for (size_t i = 0; i < ex.size(); ++i) {
    if (chosen[i]) out.push_back(static_cast<int>(i));
  }
  return out;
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

  ProgressBoard board(stderr, options.live_progress);
  std::vector<Job> jobs = PlanJobs(options);
  RunJobs(options, root, jobs_at_once, &board, &jobs);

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
