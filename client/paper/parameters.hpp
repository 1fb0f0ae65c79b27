#pragma once
// The report's "Recovered parameters": the physics read off each sparse model (the pendulum's
// g and b, the oscillator's ω² and γ), its spurious terms, the lag of the ω² estimate on the
// start-up ramp, the ensembles' inclusion probabilities, and what each uncertainty mode of the
// planner did and cost.

#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "paper/paper.hpp"
#include "paper/schedule.hpp"

namespace sindyrl {

// ω² = −(coefficient of p in v') and γ = −(coefficient of v) of each recorded sparse model
// of an oscillator run (a map's: −c/dt and (1 − c)/dt), at t = the time its fit became
// available. Figure 3 draws them; the steady-phase means and the ramp lag come from them.
struct ParameterEstimate {
  double t, omega2, gamma;
};
std::vector<ParameterEstimate> OscillatorEstimates(const Experiment& e, const RunResult& r);

// One run's figures (results.json's "parameters"); null when the run has no sparse model of
// the pendulum or the oscillator.
nlohmann::ordered_json RunParameters(const Experiment& e, const RunResult& r);

void WriteRecoveredParameters(const std::vector<Job>& jobs, std::ostream& md);
// The section's headline for the report's summary ("" when none of its rows ran).
std::string RecoveredHeadline(const std::vector<Job>& jobs);

}  // namespace sindyrl
