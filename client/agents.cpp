#include "agents.hpp"

#include <stdexcept>

#include "codec/planner_codec.hpp"
#include "mechanics/mechanics.hpp"
#include "model/model_kind.hpp"
#include "names.hpp"
#include "session/session_config.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

json Library(const Environment& env) {
  const EnvDefaults d = env.defaults();
  json library = json::object();
  if (d.library_degree) library["polynomial_degree"] = *d.library_degree;
  if (!d.library_terms.empty()) library["terms"] = d.library_terms;
  if (d.angle_identities) library["angle_identities"] = *d.angle_identities;
  return library;
}

json SindyModel(const Environment& env) {
  const EnvDefaults d = env.defaults();
  return {{"kind", ModelKindName(ModelKind::kSindy)},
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
// the environment's gradient steps per refit (400 on the study's systems: with a refit every 5
// transitions that is 80 steps per new transition; a network has no structure to carry over,
// so it needs more training per new sample than STLSQ; chosen on seeds 100–104,
// docs/experiments.md), and the run's seed for its weights and minibatches.
json NnModel(const Environment& env, uint64_t seed) {
  return {{"kind", ModelKindName(ModelKind::kNn)},
          {"nn", {{"steps", env.defaults().nn_steps}, {"seed", seed}}}};
}

// SINDy-RL's window and exploration (the oscillator's drift sets the window either way), with
// the environment's NN refit cadence.
json NnRefit(const Environment& env) {
  const EnvDefaults d = env.defaults();
  return {{"every", d.nn_refit_every}, {"window", d.refit_window}, {"min_samples", d.min_samples}};
}

// agent.kind dqn with the study's settings (the core's defaults) and the run's seed.
json Dqn(const std::string& observation, uint64_t seed) {
  return {{"kind", AgentKindName(AgentKind::kDqn)}, {"observation", observation}, {"seed", seed}};
}

// agent.kind dyna: SINDy-RL's model, refit every env.defaults().dyna_refit_every, a policy
// trained in each published model with the environment's settings; trained synchronously so a
// run is reproducible; act "policy" or "guided".
json Dyna(const Environment& env, uint64_t seed, const json& planner, const char* act) {
  const EnvDefaults d = env.defaults();
  json policy = d.dyna_policy;
  policy["seed"] = seed;
  policy["train"] = "sync";
  policy["act"] = act;
  json refit = OnlineRefit(env);
  refit["every"] = d.dyna_refit_every;
  json model = SindyModel(env);
  model.update(d.dyna_model);
  return {{"model", model},
          {"refit", refit},
          {"planner", planner},
          {"agent", {{"kind", AgentKindName(AgentKind::kDyna)}, {"policy", policy}}}};
}

std::vector<Agent> BuildAgents() {
  std::vector<Agent> agents;

  agents.push_back(
      {names::kSindy, "online SINDy-RL: STLSQ refit periodically on a sliding window",
       Agent::Driver::kSession, [](const Environment& env, uint64_t, const json& planner) {
         return json{{"model", SindyModel(env)}, {"refit", OnlineRefit(env)}, {"planner", planner}};
       }});

  Agent offline{names::kSindyOffline,
                "SINDy fitted once on a short random-action dataset, then fixed",
                Agent::Driver::kSession, [](const Environment& env, uint64_t, const json& planner) {
                  return json{{"model", SindyModel(env)},
                              {"refit", {{"every", 0}, {"window", 0}, {"min_samples", 1}}},
                              {"planner", planner}};
                }};
  offline.offline = true;
  agents.push_back(offline);

  // The study's least-squares baseline: ridge α = 1e-4, refit every 100 on the latest 2,000.
  agents.push_back(
      {names::kLs, "ridge least squares on the same library, no thresholding",
       Agent::Driver::kSession, [](const Environment& env, uint64_t, const json& planner) {
         return json{
             {"model",
              {{"kind", ModelKindName(ModelKind::kLs)},
               {"library", Library(env)},
               {"optimizer", {{"alpha", 1e-4}}}}},
             {"refit",
              {{"every", 100}, {"window", 2000}, {"min_samples", env.defaults().min_samples}}},
             {"planner", planner}};
       }});

  // The study's neural-network model in the same loop as SINDy-RL: the daemon trains it on
  // the sliding window and plans through it (settings and their reasons: docs/experiments.md).
  agents.push_back(
      {names::kNn, "feed-forward network dynamics model (model.kind nn) in the planner",
       Agent::Driver::kSession, [](const Environment& env, uint64_t seed, const json& planner) {
         return json{{"model", NnModel(env, seed)}, {"refit", NnRefit(env)}, {"planner", planner}};
       }});

  // The study's model-free baseline, learning online in the episode it is scored on. DQNs
  // choose from their own action grid: no planner.
  auto dqn = [](std::string name, std::string description, std::string observation) {
    Agent a{std::move(name), std::move(description), Agent::Driver::kSession,
            [observation](const Environment&, uint64_t seed, const json&) {
              return json{{"agent", Dqn(observation, seed)}};
            }};
    a.plans = false;
    return a;
  };
  agents.push_back(
      dqn(names::kDqn, "model-free DQN on the state (agent.kind dqn), online", "state"));
  // The tracking task is not Markov in the state alone: the reference is part of it.
  agents.push_back(dqn(names::kDqnRef, "DQN observing the state and the cost's reference, online",
                       "state+reference"));
  Agent trained = dqn(names::kDqnRefTrained,
                      "dqn-ref after " + std::to_string(kDqnTrainingEpisodes) +
                          " training episodes in the same session; scored greedily",
                      "state+reference");
  trained.act_options = {{"greedy", true}};
  trained.training_episodes = kDqnTrainingEpisodes;
  agents.push_back(trained);

  // Policies learned in the model (agent.kind dyna): the policy alone, and the planner it
  // guides (before the first trained policy the planner acts in both).
  agents.push_back({names::kDyna,
                    "SINDy-RL's model plus a policy trained in it after each refit; acts with "
                    "the policy (agent.kind dyna)",
                    Agent::Driver::kSession,
                    [](const Environment& env, uint64_t seed, const json& planner) {
                      return Dyna(env, seed, planner, "policy");
                    }});
  agents.push_back(
      {names::kDynaGuided, "dyna with the planner seeded by the policy's rollout (act guided)",
       Agent::Driver::kSession, [](const Environment& env, uint64_t seed, const json& planner) {
         return Dyna(env, seed, planner, "guided");
       }});

  agents.push_back({names::kOracle, "the true dynamics inside the core's planner, client side",
                    Agent::Driver::kOracle, nullptr});
  Agent zero{names::kZero, "u = 0 throughout", Agent::Driver::kZero, nullptr};
  zero.plans = false;
  agents.push_back(zero);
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

json SessionBody(const Agent& agent, const Environment& env, uint64_t seed,
                 const PlannerOptions& planner) {
  json body = env.SessionProblem();
  if (agent.session) body.update(agent.session(env, seed, PlannerJson(planner)));
  body["name"] = env.name() + "-" + agent.name + "-seed" + std::to_string(seed);
  return body;
}

PlannerOptions AgentPlannerOptions(const Environment& env, std::optional<PlannerOptions::Kind> kind,
                                   uint64_t seed) {
  const EnvDefaults d = env.defaults();
  const PlannerOptions::Kind k = kind.value_or(d.planner);
  PlannerOptions p;
  // The environment's settings per kind (EnvDefaults has one field per kind).
  switch (k) {
    case PlannerOptions::Kind::kRandomShooting:
      p = d.random_shooting;
      break;
    case PlannerOptions::Kind::kCem:
      p = d.cem;
      break;
    case PlannerOptions::Kind::kIlqr:
      if (d.ilqr) {
        p = *d.ilqr;
      } else {
        // No measured iLQR settings on this environment: CEM's horizon, the contract's defaults.
        p = d.cem;
        p.kind = PlannerOptions::Kind::kIlqr;
        p.ilqr = IlqrOptions{};
      }
      break;
  }
  p.seed = seed;
  return p;
}

void CompleteSessionBody(const Environment& env, json* body) {
  if (!body->contains("model") || !(*body)["model"].is_object()) return;
  json& model = (*body)["model"];
  const json mechanics = env.defaults().mechanics;
  if (model.value("form", "") != ModelFormName(ModelForm::kMassMatrix)) return;
  if (!model.contains("mechanics") && !mechanics.is_null()) model["mechanics"] = mechanics;
  // The environment's explicit library does not apply to the form (its libraries follow from
  // the mechanics); a library the run set itself stays, for the daemon to refuse by name.
  if (model.contains("library") && model["library"] == Library(env)) model.erase("library");
}

json PlannerJson(const PlannerOptions& p) {
  // Integrator and ilqr.warm_start only where an environment's settings ask for them, so the
  // other sessions' bodies stay as they were.
  codec::PlannerJsonStyle style;
  style.defaults = false;
  return codec::PlannerToJson(p, style);
}

}  // namespace sindyrl
