// The report a reader opens: the findings first, a failed swing-up without an upright step,
// the equations folded, run times that do not read 0.0.
#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "paper/paper.hpp"
#include "paper/report.hpp"
#include "runner.hpp"

namespace sindyrl {
namespace {

using nlohmann::json;
using nlohmann::ordered_json;

// A finished pendulum-sindy run of 400 steps: its summary as the runner writes it.
Job PendulumRun(uint64_t seed, bool success, int upright_from, double wall_seconds) {
  Job j;
  j.experiment = ExperimentIndex("pendulum-sindy");
  j.seed = seed;
  j.dir = "runs/pendulum-sindy-seed" + std::to_string(seed);
  RunResult r;
  EpisodeResult e;
  e.summary["episode"] = 1;
  e.summary["env_steps"] = 400;
  r.episodes.push_back(e);
  ordered_json& s = r.summary;
  s["env"] = "pendulum";
  s["agent"] = "sindy";
  s["seed"] = seed;
  s["steps"] = 400;
  s["success"] = success;
  s["upright_from_step"] = upright_from;
  s["last100_max_error"] = success ? 0.1 : 2.0;
  s["final_equations"] = {"(thdot)' = -9.810 sin_th", "(sin_th)' =  1.000 cos_th thdot"};
  s["model_version"] = 3;
  s["wall_seconds"] = wall_seconds;
  j.result = r;
  return j;
}

std::string ReportOf(const std::vector<Job>& jobs) {
  PaperOptions options;
  options.seeds = static_cast<int>(jobs.size());
  return Report(options, jobs, {}, json::object(), {}, 1.0);
}

TEST_CASE("a failed swing-up has no first upright step", "[paper]") {
  const std::vector<Job> jobs = {PendulumRun(0, true, 250, 1.5), PendulumRun(1, false, 391, 1.5)};
  CHECK(UprightCell(&jobs[0]) == "250");
  CHECK(UprightCell(&jobs[1]) == "—");  // upright for its last 9 steps only
  Job failed;
  CHECK(UprightCell(&failed) == "failed");
  const std::string md = ReportOf(jobs);
  INFO(md);
  CHECK_THAT(md, Catch::Contains("| 1 / 2 | 250, — | 0.100, 2.000 |"));
  CHECK_THAT(md, !Catch::Contains("391"));
}

TEST_CASE("the report opens with each section's headline, linked", "[paper]") {
  const std::string md = ReportOf({PendulumRun(0, true, 250, 1.5), PendulumRun(1, true, 260, 1.5)});
  INFO(md);
  const size_t summary = md.find("## Summary\n");
  REQUIRE(summary != std::string::npos);
  CHECK(summary < md.find("## Pendulum swing-up"));
  CHECK_THAT(md, Catch::Contains("- [Pendulum swing-up](#pendulum-swing-up): online SINDy-RL "
                                 "(σ = 0.01) swings up in 2 of 2 seeds.\n"));
  CHECK_THAT(md, Catch::Contains("- [What each experiment cost](#what-each-experiment-cost): 2 "
                                 "runs, 800 environment steps, 3 s of run time.\n"));
  CHECK(Slug("Table 1: oscillator tracking MSE") == "table-1-oscillator-tracking-mse");
  CHECK(Slug("What each experiment cost") == "what-each-experiment-cost");
}

TEST_CASE("seeds with the same equations share one folded block", "[paper]") {
  std::vector<Job> jobs = {PendulumRun(0, true, 250, 1.5), PendulumRun(1, true, 260, 1.5),
                           PendulumRun(2, true, 255, 1.5)};
  jobs[2].result->summary["final_equations"] = {"(thdot)' = -9.790 sin_th"};
  const std::string md = ReportOf(jobs);
  INFO(md);
  CHECK_THAT(md, Catch::Contains("<details><summary>SINDy-RL online (<code>pendulum-sindy</code>): "
                                 "2 different sets of equations in seeds 0, 1, 2</summary>\n\n"
                                 "Seeds 0, 1:\n\n```\n(thdot)' = -9.810 sin_th\n"));
  CHECK_THAT(md, Catch::Contains("Seed 2:\n\n```\n(thdot)' = -9.790 sin_th\n```\n\n</details>"));
}

TEST_CASE("run times under a second read in milliseconds", "[paper]") {
  const std::string md =
      ReportOf({PendulumRun(0, true, 250, 0.0042), PendulumRun(1, true, 250, 0.0046)});
  INFO(md);
  CHECK_THAT(md, Catch::Contains("| wall time per run (ms) |"));
  CHECK_THAT(md, Catch::Contains("| `pendulum-sindy` | 2 | 400 | 3 | 4.4 | 0.0 |"));
  const std::string slow = ReportOf({PendulumRun(0, true, 250, 12.3456)});
  CHECK_THAT(slow, Catch::Contains("| `pendulum-sindy` | 1 | 400 | 3 | 12,346 | 12.3 |"));
}

}  // namespace
}  // namespace sindyrl
