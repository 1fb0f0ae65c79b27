#pragma once
// `paper`'s report: report.md (the tables, the final equations, the figures, the problems) and
// results.json (every run's summary and each experiment's aggregate).

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "paper_figures.hpp"
#include "paper_schedule.hpp"

namespace sindyrl {

std::string Report(const PaperOptions& options, const std::vector<Job>& jobs,
                   const std::vector<Figure>& figures, const nlohmann::json& daemon,
                   const std::vector<std::string>& warnings, double seconds);

// Each run's final equations, a fenced block per seed (or why there are none).
void WriteFinalEquations(const std::vector<const Job*>& runs, std::ostream& md);

nlohmann::ordered_json ResultsJson(const PaperOptions& options, const std::vector<Job>& jobs,
                                   const nlohmann::json& daemon, double seconds);

}  // namespace sindyrl
