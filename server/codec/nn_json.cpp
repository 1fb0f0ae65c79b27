// model.kind nn: the network's training options and the report of a fitted network.

#include "codec/kind_codecs.hpp"
#include "limits/budget.hpp"

namespace sindyrl::codec {

std::vector<int> HiddenSizes(const json& v, const std::string& field, bool request) {
  Array(v, field);
  // The core allows at most 8; reading a huge list first would only waste time.
  if (request && v.size() > 64) ThrowInvalid(field + " must list 1 to 8 hidden layer sizes");
  std::vector<int> out;
  for (size_t i = 0; i < v.size(); ++i) out.push_back(IntegerInt(v[i], At(field, i)));
  return out;
}

WeightInit ParseInit(const json& v, const std::string& field) {
  const std::string name = String(v, field);
  const std::optional<WeightInit> init = ParseWeightInit(name);
  if (!init) {
    ThrowInvalid(field + " must be he_uniform, he_normal, xavier_uniform or lecun_uniform, got " +
                 Shown(v));
  }
  return *init;
}

std::string Architecture(const std::vector<int>& layers) {
  std::string s;
  for (size_t i = 0; i < layers.size(); ++i) {
    if (i) s += '-';  // not ("-" + ...): GCC 12 warns falsely there (-Wrestrict, bug 105329)
    s += std::to_string(layers[i]);
  }
  return s + " relu, linear output";
}

void NoCoefficients(const std::string& why, json* out) {
  (*out)["features"] = nullptr;
  (*out)["coefficients"] = nullptr;
  (*out)["equations"] = nullptr;
  (*out)["note"] = why;
}

void ReadNnModel(const json& model, bool request, ModelOptions* m) {
  // form and mechanics are read before (and refused by the configuration's check).
  Fields f(model, "model", ModelFields());
  // A network has no feature library and is trained, not solved for.
  if (f.Has("derivative")) {
    ThrowInvalid(
        "model.derivative applies to model.kind sindy and ls; a network learns forward "
        "differences");
  }
  if (f.Has("ensemble")) ThrowInvalid("model.ensemble applies to model.kind sindy and ls only");
  if (f.Has("library")) {
    ThrowInvalid(
        "model.library does not apply to model.kind nn (a network has no feature library); "
        "remove it");
  }
  if (f.Has("optimizer")) {
    ThrowInvalid(
        "model.optimizer does not apply to model.kind nn; its training options are model.nn "
        "(hidden, lr, batch_size, steps, first_steps, init, seed)");
  }
  const json* v = f.Find("nn");
  if (!v) return;
  Fields n(*v, "model.nn", {"hidden", "lr", "batch_size", "steps", "first_steps", "init", "seed"});
  NnOptions& nn = m->nn;
  if (const json* x = n.Find("hidden")) nn.hidden = HiddenSizes(*x, n.Path("hidden"), request);
  if (const json* x = n.Find("lr")) nn.lr = Number(*x, n.Path("lr"));
  if (const json* x = n.Find("batch_size")) nn.batch_size = IntegerInt(*x, n.Path("batch_size"));
  if (const json* x = n.Find("steps")) nn.steps = IntegerInt(*x, n.Path("steps"));
  if (const json* x = n.Find("first_steps")) {
    nn.first_steps = IntegerInt(*x, n.Path("first_steps"));
  }
  if (const json* x = n.Find("init")) nn.init = ParseInit(*x, n.Path("init"));
  if (const json* x = n.Find("seed")) nn.seed = Unsigned(*x, n.Path("seed"));
}

json NnModelOptionsToJson(const ModelOptions& m) {
  const NnOptions& nn = m.nn;
  return {{"kind", ModelKindName(ModelKind::kNn)},
          {"nn",
           {{"hidden", nn.hidden},
            {"lr", nn.lr},
            {"batch_size", nn.batch_size},
            {"steps", nn.steps},
            {"first_steps", nn.first_steps},
            {"init", WeightInitName(nn.init)},
            {"seed", nn.seed}}}};
}

void AddNnReport(const NnModel& model, const SessionConfig& config, json* out) {
  NoCoefficients(
      "model.kind nn is a neural network: it has no feature library, coefficients (Ξ) or "
      "equations; network and fit describe it",
      out);
  const NnFitReport& r = model.report();
  (*out)["network"] = {{"architecture", r.architecture},
                       {"layers", r.layers},
                       {"parameters", r.parameters},
                       {"init", WeightInitName(config.model.nn.init)}};
  json& fit = (*out)["fit"];
  fit["samples"] = r.samples;
  fit["rmse"] = VectorToJson(r.rmse);
  fit["seconds"] = FiniteOrNull(r.seconds);
  fit["steps"] = r.steps;
  fit["total_steps"] = r.total_steps;
  fit["fit_index"] = r.fit_index;
  fit["initial_loss"] = FiniteOrNull(r.initial_loss);
  fit["loss"] = FiniteOrNull(r.loss);
}

}  // namespace sindyrl::codec
