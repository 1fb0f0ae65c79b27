#pragma once
// `paper`'s scheduling: one job per (experiment, seed), run J at a time on worker threads, each
// its own session, with a progress line per running job. The figures and the report read the
// finished jobs.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "paper/paper.hpp"
#include "progress.hpp"
#include "runner.hpp"

namespace sindyrl {

struct Job {
  int experiment = 0;  // index into Experiments()
  uint64_t seed = 0;
  std::string dir;  // relative to the output directory
  std::optional<RunResult> result;
  std::string error;
};

// Every experiment × seeds 0..options.seeds−1, in the table's order.
std::vector<Job> PlanJobs(const PaperOptions& options);

// Runs every job (jobs_at_once at a time), writes each run's files under root/job.dir, and
// keeps the result or the error in the job; board shows each running job. Never throws for a
// failed run.
void RunJobs(const PaperOptions& options, const std::filesystem::path& root, int jobs_at_once,
             ProgressBoard* board, std::vector<Job>* jobs);

// The jobs of one experiment, in seed order.
std::vector<const Job*> JobsOf(const std::vector<Job>& jobs, int experiment);
// The experiments the jobs run (indices into Experiments()), in the table's order.
std::vector<size_t> ExperimentsIn(const std::vector<Job>& jobs);
// The index of the experiment with this id in Experiments(), or −1.
int ExperimentIndex(const std::string& id);

// Writes text to p; throws std::runtime_error naming p.
void WriteFile(const std::filesystem::path& p, const std::string& text);

}  // namespace sindyrl
