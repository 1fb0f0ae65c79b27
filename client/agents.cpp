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

  // Baselines whose daemon side another feature provides; their settings are filled in there.
  agents.push_back({"nn", "feed-forward network model (daemon model.kind nn)",
                    Agent::Driver::kSession, [](const Environment& env, uint64_t seed) {
                      return json{{"model", {{"kind", "nn"}}},
                                  {"refit", OnlineRefit(env)},
                                  {"planner", Planner(env, seed)}};
                    }});
  agents.push_back({"dqn", "model-free DQN (daemon agent.kind dqn)", Agent::Driver::kSession,
                    [](const Environment&, uint64_t) {
                      return json{{"agent", {{"kind", "dqn"}}}};
                    }});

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
