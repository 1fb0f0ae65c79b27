#pragma once
// One closed-loop run: create the agent's controller (a session for session agents), run its
// training episodes and the scored episode through the one episode loop (episode.hpp). The
// agent sees noisy observations; every metric is computed on the true states.

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "episode.hpp"

namespace sindyrl {

struct RunOptions {
  std::string env;
  std::string agent;
  uint64_t seed = 0;
  std::optional<double> noise;  // observation σ; default: the environment's (pendulum 0.01)
  std::optional<int> steps;     // default: the environment's episode length
  std::optional<int> offline_transitions;  // sindy-offline's dataset; default the env's
  std::string server;                      // base URL; needed by session agents only
  bool record_models = false;  // GET the model at every new version (coefficient history)
  // --set PATH=JSON: replaces the session body's field at the dotted PATH ("refit.window").
  std::vector<std::pair<std::string, nlohmann::json>> overrides;
  std::function<void(int done, int total)> progress;  // after every step
};

struct RunResult {
  nlohmann::ordered_json summary;  // the --json line
  std::vector<std::string> state_names, observation_names;
  std::vector<RunRow> rows;      // T + 1: one per step, then the final state
  nlohmann::json model_history;  // GET .../model/history (null without a session)
  // record_models: {"version", "step" (transitions pushed when first seen), "model"} per version.
  nlohmann::json models = nlohmann::json::array();
};

// Applies one override to a session body; throws std::invalid_argument for an empty path or a
// path through a non-object.
void ApplyOverride(nlohmann::json* body, const std::string& path, const nlohmann::json& value);

// Throws std::invalid_argument for a bad env/agent/option, ApiError when the daemon refuses.
// The session is deleted at the end, also on error.
RunResult RunEpisode(const RunOptions& options);

// DIR/trajectory.csv, DIR/summary.json, DIR/model_history.json and (record_models)
// DIR/models.json. Creates DIR.
void WriteRunFiles(const RunResult& result, const std::string& dir);

// Columns t, <true state>, obs_<observation>, u, cost, model_version (%.17g).
std::string TrajectoryCsv(const RunResult& result);

// The seed of the exploration stream (sindy-offline's dataset), kept apart from the episode's
// stream so the episode sees the same initial state and noise as every other agent.
uint64_t ExplorationSeed(uint64_t seed);
// The stream of training episode e (1, 2, ...) of an agent with training_episodes.
uint64_t TrainingSeed(uint64_t seed, int episode);

}  // namespace sindyrl
