// agent.kind dyna: the agent.policy block (the trainer, its network, how training and acting
// go, the sparse policy's library), read and written. The model, refit and planner are the
// mbrl session's, read by their own codecs.

#include "codec/kind_codecs.hpp"

namespace sindyrl::codec {
namespace {

void ReadPpo(const json& v, const std::string& path, PpoOptions* p) {
  Fields f(v, path,
           {"learning_rate", "gamma", "lambda", "clip", "batch", "minibatch", "epochs",
            "value_clip", "grad_clip", "value_coef", "entropy_coef"});
  if (const json* x = f.Find("learning_rate"))
    p->learning_rate = Number(*x, f.Path("learning_rate"));
  if (const json* x = f.Find("gamma")) p->gamma = Number(*x, f.Path("gamma"));
  if (const json* x = f.Find("lambda")) p->lambda = Number(*x, f.Path("lambda"));
  if (const json* x = f.Find("clip")) p->clip = Number(*x, f.Path("clip"));
  if (const json* x = f.Find("batch")) p->batch = IntegerInt(*x, f.Path("batch"));
  if (const json* x = f.Find("minibatch")) p->minibatch = IntegerInt(*x, f.Path("minibatch"));
  if (const json* x = f.Find("epochs")) p->epochs = IntegerInt(*x, f.Path("epochs"));
  if (const json* x = f.Find("value_clip")) p->value_clip = Number(*x, f.Path("value_clip"));
  if (const json* x = f.Find("grad_clip")) p->grad_clip = Number(*x, f.Path("grad_clip"));
  if (const json* x = f.Find("value_coef")) p->value_coef = Number(*x, f.Path("value_coef"));
  if (const json* x = f.Find("entropy_coef")) p->entropy_coef = Number(*x, f.Path("entropy_coef"));
}

void ReadGradient(const json& v, const std::string& path, GradientOptions* g) {
  Fields f(v, path, {"horizon", "batch", "learning_rate", "gamma"});
  if (const json* x = f.Find("horizon")) g->horizon = IntegerInt(*x, f.Path("horizon"));
  if (const json* x = f.Find("batch")) g->batch = IntegerInt(*x, f.Path("batch"));
  if (const json* x = f.Find("learning_rate"))
    g->learning_rate = Number(*x, f.Path("learning_rate"));
  if (const json* x = f.Find("gamma")) g->gamma = Number(*x, f.Path("gamma"));
}

// A name among a fixed few: the parsed value, or a message listing them.
template <typename T>
T Choice(const json& v, const std::string& field, std::optional<T> (*parse)(std::string_view),
         const char* names) {
  const std::optional<T> value = parse(String(v, field));
  if (!value) ThrowInvalid(field + " must be " + names + ", got " + Shown(v));
  return *value;
}

}  // namespace

void ReadDynaAgent(const json& v, bool request, AgentOptions* a) {
  Fields agent(v, "agent", {"kind", "policy"},
               " for agent.kind dyna (its options are under agent.policy)");
  const json* block = agent.Find("policy");
  if (!block) return;  // every default
  Fields f(*block, "agent.policy",
           {"trainer", "hidden", "activation", "seed", "train", "steps_per_fit", "rollout", "ppo",
            "gradient", "act", "serve", "terminal", "sparse"});
  DynaOptions& d = a->dyna;
  PolicyTrainerOptions& t = d.trainer;
  if (const json* x = f.Find("trainer")) {
    t.kind = Choice(*x, f.Path("trainer"), &ParsePolicyTrainerKind, "ppo or gradient");
  }
  if (const json* x = f.Find("hidden"))
    t.policy.hidden = HiddenSizes(*x, f.Path("hidden"), request);
  if (const json* x = f.Find("activation")) {
    t.policy.activation = Choice(*x, f.Path("activation"), &ParseActivation, "tanh or relu");
  }
  if (const json* x = f.Find("seed")) t.seed = Unsigned(*x, f.Path("seed"));
  if (const json* x = f.Find("train")) {
    d.train = Choice(*x, f.Path("train"), &ParseDynaTrain, "background or sync");
  }
  if (const json* x = f.Find("steps_per_fit"))
    d.steps_per_fit = Integer(*x, f.Path("steps_per_fit"));
  if (const json* r = f.Find("rollout")) {
    Fields rf(*r, f.Path("rollout"), {"length", "start"});
    if (const json* x = rf.Find("length")) t.rollout_length = IntegerInt(*x, rf.Path("length"));
    if (const json* x = rf.Find("start")) {
      d.start = Choice(*x, rf.Path("start"), &ParseDynaStart, "buffer or initial");
    }
  }
  if (const json* x = f.Find("ppo")) ReadPpo(*x, f.Path("ppo"), &t.ppo);
  if (const json* x = f.Find("gradient")) ReadGradient(*x, f.Path("gradient"), &t.gradient);
  if (const json* x = f.Find("act"))
    d.act = Choice(*x, f.Path("act"), &ParseDynaAct, "policy or guided");
  if (const json* x = f.Find("serve"))
    d.serve = Choice(*x, f.Path("serve"), &ParseDynaServe, "nn or sparse");
  if (const json* x = f.Find("terminal"))
    d.terminal = Choice(*x, f.Path("terminal"), &ParseDynaTerminal, "value or none");
  if (const json* s = f.Find("sparse")) {
    Fields sf(*s, f.Path("sparse"), {"library"});
    if (const json* lib = sf.Find("library")) {
      // Read as the model's library is, from nothing; only the degree given neither a degree
      // nor terms is the sparse policy's own (3, sindy-rl's).
      LibraryOptions& l = d.sparse.library;
      const int degree = l.polynomial_degree.value_or(3);
      l = LibraryOptions();
      ReadLibrary(*lib, sf.Path("library"), request, &l);
      if (!l.polynomial_degree && l.terms.empty()) l.polynomial_degree = degree;
    }
  }
}

json DynaAgentOptionsToJson(const AgentOptions& a, const SessionConfig& c) {
  const DynaOptions& d = a.dyna;
  const PolicyTrainerOptions& t = d.trainer;
  const PpoOptions& p = t.ppo;
  const GradientOptions& g = t.gradient;
  // The library resolves an unset angle_identities as the model's does.
  const AngleIdentities identities = d.sparse.library.angle_identities.value_or(
      c.angles.empty() ? AngleIdentities::kKeep : AngleIdentities::kReduce);
  json policy = {{"trainer", PolicyTrainerKindName(t.kind)},
                 {"hidden", t.policy.hidden},
                 {"activation", ActivationName(t.policy.activation)},
                 {"seed", t.seed},
                 {"train", DynaTrainName(d.train)},
                 {"steps_per_fit", d.steps_per_fit},
                 {"rollout", {{"length", t.rollout_length}, {"start", DynaStartName(d.start)}}},
                 {"ppo",
                  {{"learning_rate", p.learning_rate},
                   {"gamma", p.gamma},
                   {"lambda", p.lambda},
                   {"clip", p.clip},
                   {"batch", p.batch},
                   {"minibatch", p.minibatch},
                   {"epochs", p.epochs},
                   {"value_clip", p.value_clip},
                   {"grad_clip", p.grad_clip},
                   {"value_coef", p.value_coef},
                   {"entropy_coef", p.entropy_coef}}},
                 {"gradient",
                  {{"horizon", g.horizon},
                   {"batch", g.batch},
                   {"learning_rate", g.learning_rate},
                   {"gamma", g.gamma}}},
                 {"act", DynaActName(d.act)},
                 {"serve", DynaServeName(d.serve)},
                 {"terminal", DynaTerminalName(d.terminal)},
                 {"sparse", {{"library", LibraryOptionsToJson(d.sparse.library, identities)}}}};
  return {{"kind", AgentKindName(AgentKind::kDyna)}, {"policy", std::move(policy)}};
}

}  // namespace sindyrl::codec
