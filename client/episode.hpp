#pragma once
// One episode, the same loop for every controller and for training and scored episodes: draw
// x_0 from the episode's stream, observe it (noise from the same stream), then per step clip
// the action, step the true simulator, observe, and hand the transition to the controller.

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "controller.hpp"
#include "core/random.hpp"
#include "envs.hpp"

namespace sindyrl {

struct RunRow {
  double t = 0.0;
  Eigen::VectorXd x, obs;         // true state, what the agent saw
  std::optional<double> u, cost;  // empty on the final row
  int64_t model_version = 0;
};

struct EpisodeRecord {
  std::vector<RunRow> rows;  // steps + 1: one per step, then the final state
  Trajectory trajectory;     // the true states, for the environment's metrics
};

// rng: the episode's stream (envs.hpp: the initial state, then the noise). progress(done,
// steps) after every step, when set. pace > 0: the transition of step k reaches the controller
// no earlier than k·dt/pace after the episode began (steady clock), as a controller on
// hardware running `pace` times faster than real time would see it; 0: at once.
EpisodeRecord RunOneEpisode(const Environment& env, Controller* controller, Rng* rng, double sigma,
                            int steps, const std::function<void(int done, int total)>& progress,
                            double pace = 0.0);

}  // namespace sindyrl
