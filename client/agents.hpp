#pragma once
// The agents `run` and `paper` know, one table entry each: how to configure the session (its
// model, refit and planner) and how the client drives it. Adding an agent is adding an entry.

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "envs.hpp"
#include "planner/planner_kinds.hpp"

namespace sindyrl {

struct Agent {
  enum class Driver {
    kSession,  // the daemon plans: act → simulate → POST /step
    kOracle,   // the core's planner, client side, with the true dynamics
    kZero,     // u = 0, no session
  };
  std::string name;
  std::string description;
  Driver driver = Driver::kSession;
  // kSession: the agent's part of the session body (model, refit, planner, agent), merged over
  // the environment's problem; planner is the run's planner object (PlannerJson).
  std::function<nlohmann::json(const Environment& env, uint64_t seed,
                               const nlohmann::json& planner)>
      session;
  // Whether a planner chooses its actions (false: the DQNs and the zero action).
  bool plans = true;
  // Before the episode: collect env.defaults().offline_transitions noise-free transitions under
  // uniform random actions from the initial-state distribution, push them, refit once.
  bool offline = false;
  // Merged into every act and step body of the scored episode (e.g. {"greedy": true}).
  nlohmann::json act_options = nlohmann::json::object();
  // Before the scored episode: this many whole episodes through the same session, from their
  // own initial states (a stream apart from the episode's), without act_options. DQN trained
  // for longer than the study's one episode.
  int training_episodes = 0;
};

const std::vector<Agent>& Agents();
// Throws std::invalid_argument naming the known agents.
const Agent& FindAgent(const std::string& name);

// The whole POST /v1/sessions body for this agent on this environment.
nlohmann::json SessionBody(const Agent& agent, const Environment& env, uint64_t seed,
                           const PlannerOptions& planner);

// What a body needs once the run's overrides are in: a mass-matrix model (model.form
// mass_matrix) gets the environment's mechanics unless it states its own.
void CompleteSessionBody(const Environment& env, nlohmann::json* body);

// The planner every planning agent shares on env (the oracle too): the environment's settings
// for `kind` (default: the environment's kind) with the run's seed.
PlannerOptions AgentPlannerOptions(const Environment& env, std::optional<PlannerOptions::Kind> kind,
                                   uint64_t seed);
// The session body's planner object (the daemon's codec, codec/planner_codec.hpp).
nlohmann::json PlannerJson(const PlannerOptions& planner);

}  // namespace sindyrl
