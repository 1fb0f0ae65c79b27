#pragma once
// One closed-loop run: create the agent's controller (a session for session agents), run its
// training episodes and then the scored episodes through the one episode loop (episode.hpp),
// all in one session: the buffer and the model carry over from episode to episode, and each
// episode starts afresh from its own seeded draw. The agent sees noisy observations; every
// metric is computed on the true states.

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "episode.hpp"
#include "planner/planner.hpp"

namespace sindyrl {

struct RunOptions {
  std::string env;
  std::string agent;
  uint64_t seed = 0;
  std::optional<double> noise;  // observation σ; default: the environment's (pendulum 0.01)
  std::optional<int> steps;     // default: the environment's episode length
  int episodes = 1;             // scored episodes, one session for all
  // Real-time factor of every episode (episode.hpp): 1 steps at the environment's dt, 0 as fast
  // as the agent answers.
  double pace = 0.0;
  // The planner of a planning agent (the oracle too): default the environment's kind, always
  // with the environment's settings for that kind.
  std::optional<PlannerOptions::Kind> planner;
  std::optional<int> offline_transitions;  // sindy-offline's dataset; default the env's
  std::string server;                      // base URL; needed by session agents only
  bool record_models = false;  // GET the model at every new version (coefficient history)
  // --set PATH=JSON: replaces the session body's field at the dotted PATH ("refit.window").
  std::vector<std::pair<std::string, nlohmann::json>> overrides;
  // After every step of the scored episodes; done and total count over all of them.
  std::function<void(int done, int total)> progress;
};

struct EpisodeResult {
  std::vector<RunRow> rows;        // T + 1: one per step, then the final state
  nlohmann::ordered_json summary;  // its entry of the summary's "episodes"
};

struct RunResult {
  // The --json line: the last episode's keys, and "episodes" (one entry per episode) when
  // there were several.
  nlohmann::ordered_json summary;
  std::vector<std::string> state_names, observation_names;
  std::vector<EpisodeResult> episodes;  // the scored episodes, in order
  nlohmann::json model_history;         // GET .../model/history (null without a session)
  // record_models: {"version", "step" (transitions the episodes pushed when it was first seen,
  // training episodes included), "model"} per version.
  nlohmann::json models = nlohmann::json::array();

  const std::vector<RunRow>& rows() const { return episodes.back().rows; }  // the last episode's
};

// Applies one override to a session body; throws std::invalid_argument for an empty path or a
// path through a non-object.
void ApplyOverride(nlohmann::json* body, const std::string& path, const nlohmann::json& value);

// Throws std::invalid_argument for a bad env/agent/option, ApiError when the daemon refuses.
// The session is deleted at the end, also on error.
RunResult RunAgent(const RunOptions& options);

// DIR/trajectory.csv (the last episode's, as the summary's keys), with several episodes also
// DIR/trajectory_ep<E>.csv for E = 1..N, DIR/summary.json, DIR/model_history.json and
// (record_models) DIR/models.json. Creates DIR.
void WriteRunFiles(const RunResult& result, const std::string& dir);
// The trajectory file name of episode e (1-based) of a run of n episodes.
std::string TrajectoryFile(int episode, int episodes);

// Columns t, <true state>, obs_<observation>, u, cost, model_version (%.17g), of the scored
// episode `index` (0-based; default the last).
std::string TrajectoryCsv(const RunResult& result, std::optional<size_t> index = std::nullopt);

// The seed of the exploration stream (sindy-offline's dataset), kept apart from the episode's
// stream so the episode sees the same initial state and noise as every other agent.
uint64_t ExplorationSeed(uint64_t seed);
// The stream of training episode e (1, 2, ...) of an agent with training_episodes.
uint64_t TrainingSeed(uint64_t seed, int episode);
// The stream of scored episode e (1, 2, ...): the run's seed itself for the first, so episode 1
// of a run is the run of one episode.
uint64_t EpisodeSeed(uint64_t seed, int episode);

}  // namespace sindyrl
