#pragma once
// The report's "Beyond the study": Pendulum-v1 learning curves against the RL literature's
// anchors, the cart-pole swing-up per seed, and what each experiment cost.

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "paper/schedule.hpp"

namespace sindyrl {

// rl-baselines3-zoo's benchmark table for Pendulum-v1: mean ± std of the return after 20,000
// environment steps.
struct Anchor {
  const char* algorithm;
  double mean, std;
};
inline constexpr Anchor kPendulumAnchors[] = {{"SAC", -157.0, 89.0}, {"TD3", -152.0, 90.0}};
inline constexpr int64_t kAnchorSteps = 20000;

// The cart-pole target: swung up and staying up within this many environment steps.
inline constexpr int64_t kCartpoleStepBudget = 1000;
// The moonshot: PILCO's reported ~17.5 s of interaction.
inline constexpr int64_t kCartpolePilcoSteps = 350;

// What one run cost: every environment step it took (offline data and training episodes
// included), the model versions it published (refits), the DQN's gradient steps, wall time.
struct RunCost {
  int64_t env_steps = 0;
  int64_t refits = 0;
  int64_t gradient_steps = -1;  // DQN only
  double wall_seconds = 0.0;
};
RunCost CostOf(const Job& job);

// Environment steps until it first stays upright (steps before the first successful episode
// plus that episode's upright_from_step), or −1 when no episode succeeded.
int64_t StepsUntilUpright(const RunResult& result);

// Mean of a run's returns over episodes first..last (1-based, clipped to what it has).
double MeanReturn(const RunResult& r, size_t first, size_t last);

// Milliseconds of wall time per environment step, one per finished run (simulation, HTTP,
// planning and any training; the paper's other runs share the machine).
std::vector<double> MsPerEnvStep(const std::vector<const Job*>& runs);

// Writes the section when the jobs hold any gym-pendulum or cartpole experiment.
void WriteBeyondTheStudy(const std::vector<Job>& jobs, std::ostream& md);
// One line per experiment: environment steps, refits, wall time.
void WriteCosts(const std::vector<Job>& jobs, std::ostream& md);
// The sections' headlines for the report's summary ("" when none of their rows ran).
std::string BeyondHeadline(const std::vector<Job>& jobs);
std::string CostsHeadline(const std::vector<Job>& jobs);

}  // namespace sindyrl
