#include "agents.hpp"

#include <stdexcept>

namespace sindyrl {

using nlohmann::json;

namespace {

json Planner(const Environment& env, uint64_t seed) {
  const EnvDefaults d = env.defaults();
  return {{"kind", "random_shooting"},
          {"horizon", d.horizon},
          {"population", d.population},
          {"seed", seed}};
}

json Library(const Environment& env) {
  return {{"polynomial_degree", env.defaults().library_degree}};
}

json SindyModel(const Environment& env) {
  const EnvDefaults d = env.defaults();
  return {{"kind", "sindy"},
          {"library", Library(env)},
          {"optimizer",
           {{"threshold", d.threshold},
            {"alpha", d.stlsq_alpha},
            {"max_iter", 20},
            {"normalize_columns", false},
            {"unbias", true}}}};
}

json OnlineRefit(const Environment& env) {
  const EnvDefaults d = env.defaults();
  return {{"every", d.refit_every}, {"window", d.refit_window}, {"min_samples", d.min_samples}};
}

// Episodes dqn-ref-trained learns from before the scored one. The one-off check in
// docs/baselines.md reached its plateau (≈ 0.03) from the fourth online episode on.
constexpr int kDqnTrainingEpisodes = 5;

// model.kind nn: the core's network and optimiser (the study's 2 × 64 ReLU layers, Adam 1e-3),
// 400 gradient steps per refit, and the run's seed for its weights and minibatches. With a
// refit every 5 transitions that is 80 steps per new transition: a network has no structure
// to carry over, so it needs more training per new sample than STLSQ. Chosen on seeds
// 100–104 (docs/experiments.md).
json NnModel(uint64_t seed) { return {{"kind", "nn"}, {"nn", {{"steps", 400}, {"seed", seed}}}}; }

// SINDy-RL's window and exploration (the oscillator's drift sets the window either way), with
// refits twice as often.
json NnRefit(const Environment& env) {
  const EnvDefaults d = env.defaults();
  return {{"every", 5}, {"window", d.refit_window}, {"min_samples", d.min_samples}};
}

// agent.kind dqn with the study's settings (the core's defaults) and the run's seed.
json Dqn(const std::string& observation, uint64_t seed) {
  return {{"kind", "dqn"}, {"observation", observation}, {"seed", seed}};
}

std::vector<Agent> BuildAgents() {
  std::vector<Agent> agents;

  agents.push_back({"sindy", "online SINDy-RL: STLSQ refit periodically on a sliding window",
                    Agent::Driver::kSession, [](const Environment& env, uint64_t seed) {
                      return json{{"model", SindyModel(env)},
                                  {"refit", OnlineRefit(env)},
                                  {"planner", Planner(env, seed)}};
                    }});

  Agent offline{"sindy-offline", "SINDy fitted once on a short random-action dataset, then fixed",
                Agent::Driver::kSession, [](const Environment& env, uint64_t seed) {
                  return json{{"model", SindyModel(env)},
                              {"refit", {{"every", 0}, {"window", 0}, {"min_samples", 1}}},
                              {"planner", Planner(env, seed)}};
                }};
  offline.offline = true;
  agents.push_back(offline);

  // The study's least-squares baseline: ridge α = 1e-4, refit every 100 on the latest 2,000.
  agents.push_back(
      {"ls", "ridge least squares on the same library, no thresholding", Agent::Driver::kSession,
       [](const Environment& env, uint64_t seed) {
         return json{
             {"model",
              {{"kind", "ls"}, {"library", Library(env)}, {"optimizer", {{"alpha", 1e-4}}}}},
             {"refit",
              {{"every", 100}, {"window", 2000}, {"min_samples", env.defaults().min_samples}}},
             {"planner", Planner(env, seed)}};
       }});

  // The study's neural-network model in the same loop as SINDy-RL: the daemon trains it on
  // the sliding window and plans through it (settings and their reasons: docs/experiments.md).
  agents.push_back({"nn", "feed-forward network dynamics model (model.kind nn) in the planner",
                    Agent::Driver::kSession, [](const Environment& env, uint64_t seed) {
                      return json{{"model", NnModel(seed)},
                                  {"refit", NnRefit(env)},
                                  {"planner", Planner(env, seed)}};
                    }});

  // The study's model-free baseline, learning online in the episode it is scored on.
  agents.push_back({"dqn", "model-free DQN on the state (agent.kind dqn), online",
                    Agent::Driver::kSession, [](const Environment&, uint64_t seed) {
                      return json{{"agent", Dqn("state", seed)}};
                    }});
  // The tracking task is not Markov in the state alone: the reference is part of it.
  agents.push_back({"dqn-ref", "DQN observing the state and the cost's reference, online",
                    Agent::Driver::kSession, [](const Environment&, uint64_t seed) {
                      return json{{"agent", Dqn("state+reference", seed)}};
                    }});
  Agent trained{"dqn-ref-trained",
                "dqn-ref after " + std::to_string(kDqnTrainingEpisodes) +
                    " training episodes in the same session; scored greedily",
                Agent::Driver::kSession, [](const Environment&, uint64_t seed) {
                  return json{{"agent", Dqn("state+reference", seed)}};
                }};
  trained.act_options = {{"greedy", true}};
  trained.training_episodes = kDqnTrainingEpisodes;
  agents.push_back(trained);

  agents.push_back({"oracle", "the true dynamics inside the core's planner, client side",
                    Agent::Driver::kOracle, nullptr});
  agents.push_back({"zero", "u = 0 throughout", Agent::Driver::kZero, nullptr});
  return agents;
}

}  // namespace

const std::vector<Agent>& Agents() {
  static const std::vector<Agent> agents = BuildAgents();
  return agents;
}

const Agent& FindAgent(const std::string& name) {
  std::string known;
  for (const Agent& a : Agents()) {
    if (a.name == name) return a;
    known += (known.empty() ? "" : ", ") + a.name;
  }
  throw std::invalid_argument("unknown agent '" + name + "'; expected one of: " + known);
}

json SessionBody(const Agent& agent, const Environment& env, uint64_t seed) {
  json body = env.SessionProblem();
  if (agent.session) body.update(agent.session(env, seed));
  body["name"] = env.name() + "-" + agent.name + "-seed" + std::to_string(seed);
  return body;
}

PlannerOptions AgentPlannerOptions(const Environment& env, uint64_t seed) {
  const EnvDefaults d = env.defaults();
  PlannerOptions p;
  p.kind = PlannerOptions::Kind::kRandomShooting;
  p.horizon = d.horizon;
  p.population = d.population;
  p.seed = seed;
  return p;
}

}  // namespace sindyrl
