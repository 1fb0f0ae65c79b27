// agent.kind dqn: the Q-network's options and the report of its training state.

#include "codec/kind_codecs.hpp"

namespace sindyrl::codec {

void ReadDqnAgent(const json& v, bool request, AgentOptions* a) {
  Fields f(v, "agent",
           {"kind", "hidden", "actions", "epsilon_start", "epsilon_decay", "epsilon_min",
            "buffer_capacity", "gamma", "lr", "batch_size", "target_sync", "loss", "observation",
            "init", "seed"});
  DqnOptions& d = a->dqn;
  if (const json* x = f.Find("hidden")) d.hidden = HiddenSizes(*x, f.Path("hidden"), request);
  if (const json* x = f.Find("actions")) d.actions = IntegerInt(*x, f.Path("actions"));
  if (const json* x = f.Find("epsilon_start")) {
    d.epsilon_start = Number(*x, f.Path("epsilon_start"));
  }
  if (const json* x = f.Find("epsilon_decay")) {
    d.epsilon_decay = Number(*x, f.Path("epsilon_decay"));
  }
  if (const json* x = f.Find("epsilon_min")) d.epsilon_min = Number(*x, f.Path("epsilon_min"));
  if (const json* x = f.Find("buffer_capacity")) {
    d.buffer_capacity = Integer(*x, f.Path("buffer_capacity"));
  }
  if (const json* x = f.Find("gamma")) d.gamma = Number(*x, f.Path("gamma"));
  if (const json* x = f.Find("lr")) d.lr = Number(*x, f.Path("lr"));
  if (const json* x = f.Find("batch_size")) d.batch_size = IntegerInt(*x, f.Path("batch_size"));
  if (const json* x = f.Find("target_sync")) {
    d.target_sync = IntegerInt(*x, f.Path("target_sync"));
  }
  if (const json* x = f.Find("loss")) {
    const std::optional<DqnLoss> loss = ParseDqnLoss(String(*x, f.Path("loss")));
    if (!loss) ThrowInvalid("agent.loss must be huber or squared, got " + Shown(*x));
    d.loss = *loss;
  }
  if (const json* x = f.Find("observation")) {
    const std::optional<DqnObservation> o = ParseDqnObservation(String(*x, f.Path("observation")));
    if (!o) ThrowInvalid("agent.observation must be state or state+reference, got " + Shown(*x));
    d.observation = *o;
  }
  if (const json* x = f.Find("init")) d.init = ParseInit(*x, f.Path("init"));
  if (const json* x = f.Find("seed")) d.seed = Unsigned(*x, f.Path("seed"));
}

json DqnAgentOptionsToJson(const AgentOptions& a) {
  const DqnOptions& d = a.dqn;
  return {{"kind", AgentKindName(AgentKind::kDqn)},
          {"hidden", d.hidden},
          {"actions", d.actions},
          {"epsilon_start", d.epsilon_start},
          {"epsilon_decay", d.epsilon_decay},
          {"epsilon_min", d.epsilon_min},
          {"buffer_capacity", d.buffer_capacity},
          {"gamma", d.gamma},
          {"lr", d.lr},
          {"batch_size", d.batch_size},
          {"target_sync", d.target_sync},
          {"loss", DqnLossName(d.loss)},
          {"observation", DqnObservationName(d.observation)},
          {"init", WeightInitName(d.init)},
          {"seed", d.seed}};
}

void AddDqnReport(const DqnStats& stats, const SessionConfig& c, json* out) {
  NoCoefficients(
      "agent.kind dqn learns no dynamics model: it has no Ξ, refit and predict are refused, and "
      "agent describes its Q-network",
      out);
  const DqnOptions& d = c.agent.dqn;
  const std::vector<int> layers = c.dqn_layers();
  const Eigen::VectorXd grid = Eigen::VectorXd::LinSpaced(d.actions, c.u_low(0), c.u_high(0));
  (*out)["agent"] = {{"kind", AgentKindName(AgentKind::kDqn)},
                     {"architecture", Architecture(layers)},
                     {"layers", layers},
                     {"parameters", ParameterCount(layers)},
                     {"observation", DqnObservationName(d.observation)},
                     {"action_grid", VectorToJson(grid)},
                     {"epsilon", FiniteOrNull(stats.epsilon)},
                     {"transitions", stats.transitions},
                     {"buffer_size", stats.buffer_size},
                     {"gradient_steps", stats.gradient_steps},
                     {"target_syncs", stats.target_syncs},
                     {"loss_function", DqnLossName(d.loss)},
                     {"loss", stats.loss ? FiniteOrNull(*stats.loss) : json(nullptr)}};
}

}  // namespace sindyrl::codec
