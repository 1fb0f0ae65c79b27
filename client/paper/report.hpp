#pragma once
// `paper`'s report: report.md (the tables, the final equations, the figures, the problems) and
// results.json (every run's summary and each experiment's aggregate).

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "paper/figures.hpp"
#include "paper/lqr_balance.hpp"
#include "paper/mechanics_fit.hpp"
#include "paper/schedule.hpp"

namespace sindyrl {

std::string Report(const PaperOptions& options, const std::vector<Job>& jobs,
                   const std::vector<Figure>& figures, const nlohmann::json& daemon,
                   const std::vector<std::string>& warnings, double seconds,
                   const std::vector<LqrBalance>& lqr = {},
                   const std::vector<MechanicsFit>& fits = {});

// The runs' final equations (or why there are none), folded in one <details> titled `title`
// (HTML): a fenced block per distinct set of equations, with the seeds that share it.
void WriteFinalEquations(const std::vector<const Job*>& runs, const std::string& title,
                         std::ostream& md);

// A pendulum run's first upright step: the number for a run that succeeded, "—" for one that
// failed (it has none), "failed" when the run itself failed.
std::string UprightCell(const Job* j);

// GitHub's anchor of a Markdown heading (ASCII headings): "Table 1: x y" → "table-1-x-y".
std::string Slug(const std::string& heading);

nlohmann::ordered_json ResultsJson(const PaperOptions& options, const std::vector<Job>& jobs,
                                   const nlohmann::json& daemon, double seconds);

}  // namespace sindyrl
