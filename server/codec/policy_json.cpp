#include "codec/policy_json.hpp"

#include "codec/json_read.hpp"

namespace sindyrl {

using namespace codec;  // NOLINT: the writers of this file's own layer

namespace {

json RowToJson(const Eigen::RowVectorXd& v) { return VectorToJson(v.transpose()); }

// Layer l maps a_{l-1} to act(a_{l-1}·w + b): w is inputs × outputs, as the network keeps it.
json LayersToJson(const Mlp& net) {
  json layers = json::array();
  for (const DenseLayer& l : net.layers()) {
    layers.push_back({{"w", MatrixToJson(l.w)}, {"b", RowToJson(l.b)}});
  }
  return layers;
}

json WeightsToJson(const PolicySnapshot& s) {
  const Policy& p = s.policy;
  json out = {{"layers", LayersToJson(p.net())},     {"log_std", RowToJson(p.log_std())},
              {"obs_mean", RowToJson(p.obs_mean())}, {"obs_std", RowToJson(p.obs_std())},
              {"centre", RowToJson(p.centre())},     {"half_range", RowToJson(p.half_range())}};
  if (s.value) out["value"] = {{"layers", LayersToJson(*s.value)}};
  return out;
}

}  // namespace

json PolicySnapshotToJson(const PolicySnapshot& s, const SessionConfig& c, bool weights) {
  const Mlp& net = s.policy.net();
  const std::vector<int> sizes = net.sizes();
  json architecture = {{"hidden", std::vector<int>(sizes.begin() + 1, sizes.end() - 1)},
                       {"activation", ActivationName(net.activation())},
                       {"inputs", net.input_dim()},
                       {"outputs", net.output_dim()}};
  json history = json::array();
  for (const PolicyTraining& t : s.history) {
    history.push_back({{"policy_version", t.policy_version},
                       {"model_version", t.model_version},
                       {"surrogate_return", FiniteOrNull(t.surrogate_return)},
                       {"seconds", FiniteOrNull(t.seconds)}});
  }
  const double last = s.history.empty() ? 0.0 : s.history.back().surrogate_return;
  json out = {{"policy_version", s.version},
              {"model_version", s.model_version},
              {"trainer", s.trainer},
              {"architecture", std::move(architecture)},
              {"training",
               {{"iterations", s.iterations},
                {"surrogate_steps", s.surrogate_steps},
                {"surrogate_return", s.history.empty() ? json(nullptr) : FiniteOrNull(last)},
                {"seconds", FiniteOrNull(s.seconds)},
                {"history", std::move(history)}}}};
  if (s.sparse.empty()) {
    out["sparse"] = nullptr;
  } else {
    const SparsePolicy& sp = s.sparse;
    out["sparse"] = {{"feature_names", sp.feature_names()},
                     {"coefficients", MatrixToJson(sp.coefficients())},
                     {"equations", sp.Equations(c.action_names)},
                     {"nonzero", sp.nonzero()},
                     {"surrogate_return", FiniteOrNull(s.sparse_return)},
                     // Ours, beside the contract's fields: the network's mean-action return on
                     // the same starts, and the distillation's held-out RMS action error.
                     {"network_return", FiniteOrNull(s.policy_return)},
                     {"error", FiniteOrNull(s.sparse_error)}};
  }
  if (weights) out["weights"] = WeightsToJson(s);
  return out;
}

}  // namespace sindyrl
