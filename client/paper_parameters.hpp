#pragma once
// The report's "Recovered parameters": the physics read off each sparse model (the pendulum's
// g and b, the oscillator's ω² and γ), its spurious terms, the lag of the ω² estimate on the
// start-up ramp, the ensembles' inclusion probabilities, and what each uncertainty mode of the
// planner did and cost.

#include <ostream>
#include <vector>

#include <nlohmann/json.hpp>

#include "paper.hpp"
#include "paper_schedule.hpp"

namespace sindyrl {

// One run's figures (results.json's "parameters"); null when the run has no sparse model of
// the pendulum or the oscillator.
nlohmann::ordered_json RunParameters(const Experiment& e, const RunResult& r);

void WriteRecoveredParameters(const std::vector<Job>& jobs, std::ostream& md);

}  // namespace sindyrl
