#include "store/policy_codec.hpp"

#include <cmath>
#include <memory>
#include <utility>

#include "store/store_format.hpp"

namespace sindyrl::store {
namespace {

// Layout 2 adds the value's scale after the value network; layout 1 records still read (their
// value is then not a terminal cost: its scale is unknown).
constexpr uint8_t kLayout = 2;
// Bounds on what a record may claim before anything is allocated for it.
constexpr uint32_t kMaxLayers = 64;

void PutNetwork(ByteWriter* w, const Mlp& net) {
  w->PutString(ActivationName(net.activation()));
  w->Put<uint32_t>(static_cast<uint32_t>(net.num_layers()));
  for (const DenseLayer& l : net.layers()) {
    PutMatrix(w, l.w);
    PutMatrix(w, l.b);
  }
}

Mlp GetNetwork(ByteReader* r, const std::string& where) {
  const std::string name = r->GetString();
  const std::optional<Activation> activation = ParseActivation(name);
  if (!activation) Fail(where + ": a network with the unknown activation '" + name + "'");
  const auto n = r->Get<uint32_t>();
  if (n < 1 || n > kMaxLayers) Fail(where + ": a network with " + std::to_string(n) + " layers");
  MlpParameters layers(n);
  for (DenseLayer& l : layers) {
    l.w = GetMatrix(r);
    const Eigen::MatrixXd b = GetMatrix(r);
    if (b.rows() != 1) Fail(where + ": a network whose layers do not fit together");
    l.b = b;
  }
  try {
    return Mlp(std::move(layers), *activation);
  } catch (const Error& e) {
    Fail(where + ": " + e.what());
  }
}

void PutRow(ByteWriter* w, const Eigen::RowVectorXd& v) { PutMatrix(w, v); }

Eigen::RowVectorXd GetRow(ByteReader* r, Eigen::Index n, const char* what,
                          const std::string& where) {
  const Eigen::MatrixXd m = GetMatrix(r);
  if (m.rows() != 1 || m.cols() != n) Fail(where + ": a policy's " + what + " of the wrong size");
  return m;
}

}  // namespace

FeatureLibrary SparsePolicyLibrary(const SessionConfig& config) {
  // FitSparsePolicy's: over the states, with the angle pairs of the session's problem.
  return FeatureLibrary(config.agent.dyna.sparse.library, config.state_names, config.angles);
}

std::string EncodePolicy(const PolicySnapshot& p) {
  ByteWriter w;
  w.Put<uint8_t>(kLayout);
  w.Put<int64_t>(p.version);
  w.Put<int64_t>(p.model_version);
  w.PutString(p.trainer);
  const Policy& pi = p.policy;
  PutNetwork(&w, pi.net());
  PutVector(&w, pi.u_low());
  PutVector(&w, pi.u_high());
  PutRow(&w, pi.log_std());
  PutRow(&w, pi.obs_mean());
  PutRow(&w, pi.obs_std());
  w.Put<uint8_t>(p.value ? 1 : 0);
  if (p.value) {
    PutNetwork(&w, *p.value);
    w.Put<double>(p.value_scale);
  }
  w.Put<uint8_t>(p.sparse.empty() ? 0 : 1);
  if (!p.sparse.empty()) {
    PutMatrix(&w, p.sparse.coefficients());
    // The names are a check on decode: the library is rebuilt from the configuration.
    PutStrings(&w, p.sparse.feature_names());
  }
  w.Put<double>(p.sparse_error);
  w.Put<double>(p.sparse_return);
  w.Put<double>(p.policy_return);
  w.Put<int64_t>(p.iterations);
  w.Put<int64_t>(p.surrogate_steps);
  w.Put<double>(p.seconds);
  w.Put<uint32_t>(static_cast<uint32_t>(p.history.size()));
  for (const PolicyTraining& h : p.history) {
    w.Put<int64_t>(h.policy_version);
    w.Put<int64_t>(h.model_version);
    w.Put<double>(h.surrogate_return);
    w.Put<double>(h.seconds);
    w.Put<int64_t>(h.surrogate_steps);
  }
  return std::move(w.str());
}

PolicyPtr DecodePolicy(std::string_view payload, const SessionConfig& c, const std::string& where) {
  if (c.agent.kind != AgentKind::kDyna) {
    Fail(where + ": a policy in a session whose agent.kind is " + AgentKindName(c.agent.kind));
  }
  ByteReader r(payload, where);
  const auto layout = r.Get<uint8_t>();
  if (layout != kLayout && layout != 1) {
    Fail(where + ": a policy record of layout " + std::to_string(layout) +
         "; this sindyrld reads " + std::to_string(kLayout));
  }
  auto p = std::make_shared<PolicySnapshot>();
  p->version = r.Get<int64_t>();
  p->model_version = r.Get<int64_t>();
  p->trainer = r.GetString();
  if (p->version < 1 || !ParsePolicyTrainerKind(p->trainer)) {
    Fail(where + ": a policy of version " + std::to_string(p->version) + " by trainer '" +
         p->trainer.substr(0, 40) + "'");
  }
  Mlp net = GetNetwork(&r, where);
  if (net.input_dim() != c.state_dim() || net.output_dim() != c.action_dim()) {
    Fail(where + ": a policy network of the wrong size for this session's states and actions");
  }
  const Eigen::VectorXd u_low = GetVector(&r);
  const Eigen::VectorXd u_high = GetVector(&r);
  if (u_low.size() != c.action_dim() || u_high.size() != c.action_dim()) {
    Fail(where + ": a policy's bounds of the wrong size");
  }
  Eigen::RowVectorXd log_std = GetRow(&r, c.action_dim(), "log-std", where);
  const Eigen::RowVectorXd obs_mean = GetRow(&r, c.state_dim(), "observation mean", where);
  const Eigen::RowVectorXd obs_std = GetRow(&r, c.state_dim(), "observation std", where);
  try {
    p->policy = Policy(std::move(net), u_low, u_high, std::move(log_std), obs_mean, obs_std);
  } catch (const Error& e) {
    Fail(where + ": " + e.what());
  }
  const auto has_value = r.Get<uint8_t>();
  if (has_value > 1) Fail(where + ": a policy with an unknown value-network tag");
  if (has_value) {
    p->value = GetNetwork(&r, where);
    if (p->value->input_dim() != c.state_dim() || p->value->output_dim() != 1) {
      Fail(where + ": a value network of the wrong size for this session's states");
    }
    p->value_scale = layout == 1 ? NAN : r.Get<double>();
  }
  const auto has_sparse = r.Get<uint8_t>();
  if (has_sparse > 1) Fail(where + ": a policy with an unknown sparse-policy tag");
  if (has_sparse) {
    Eigen::MatrixXd coefficients = GetMatrix(&r);
    const std::vector<std::string> names = GetStrings(&r);
    FeatureLibrary library;
    try {
      library = SparsePolicyLibrary(c);
    } catch (const std::exception& e) {
      Fail(where + ": cannot rebuild the sparse policy's library: " + e.what());
    }
    if (coefficients.rows() != c.action_dim() || coefficients.cols() != library.size()) {
      Fail(where + ": sparse-policy coefficients of the wrong shape for this session's library (" +
           std::to_string(coefficients.cols()) + " features; the library has " +
           std::to_string(library.size()) + ")");
    }
    if (names != library.names()) {
      Fail(where + ": a sparse policy over other features than this session's library");
    }
    // The sparse policy acts within the network's bounds, as FitSparsePolicy fits it.
    p->sparse = SparsePolicy(std::move(library), std::move(coefficients), u_low, u_high);
  }
  p->sparse_error = r.Get<double>();
  p->sparse_return = r.Get<double>();
  p->policy_return = r.Get<double>();
  p->iterations = r.Get<int64_t>();
  p->surrogate_steps = r.Get<int64_t>();
  p->seconds = r.Get<double>();
  const auto n = r.Get<uint32_t>();
  if (n > PolicySnapshot::kHistory) Fail(where + ": a policy history of " + std::to_string(n));
  r.Require(n, 3 * sizeof(int64_t) + 2 * sizeof(double));
  p->history.resize(n);
  for (PolicyTraining& h : p->history) {
    h.policy_version = r.Get<int64_t>();
    h.model_version = r.Get<int64_t>();
    h.surrogate_return = r.Get<double>();
    h.seconds = r.Get<double>();
    h.surrogate_steps = r.Get<int64_t>();
  }
  if (!r.done()) Fail(where + ": a policy record is longer than its contents");
  return p;
}

}  // namespace sindyrl::store
