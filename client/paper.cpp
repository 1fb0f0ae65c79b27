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

const std::vector<Experiment>& Experiments() {
  static const std::vector<Experiment> experiments = {
      {"pendulum-sindy", "pendulum", "sindy", 0.01, "SINDy-RL online"},
      {"pendulum-sindy-offline", "pendulum", "sindy-offline", 0.0, "SINDy offline"},
      {"oscillator-sindy", "oscillator", "sindy", 0.0, "SINDy-RL online"},
      {"oscillator-nn", "oscillator", "nn", 0.0, "NN model"},
      {"oscillator-dqn", "oscillator", "dqn", 0.0, "DQN (state), online"},
      {"oscillator-dqn-ref", "oscillator", "dqn-ref", 0.0, "DQN (state + reference), online"},
      {"oscillator-dqn-ref-trained", "oscillator", "dqn-ref-trained", 0.0,
       "DQN (state + reference), trained 5 episodes first, scored greedy"},
      {"oscillator-ls", "oscillator", "ls", 0.0, "LS (ridge α = 1e-4)"},
      {"oscillator-oracle", "oscillator", "oracle", 0.0, "oracle (true model; spec ≈ 0.010)"},
      {"oscillator-zero", "oscillator", "zero", 0.0, "zero action (spec 0.50)"},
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
