#include "learner/sparse_learner.hpp"

#include <algorithm>
#include <optional>

#include "optimizer/gram_stlsq.hpp"

namespace sindyrl {
namespace {

FeatureLibrary BuildLibrary(const SessionConfig& c) {
  try {
    return FeatureLibrary(c.model.library, c.variable_names());
  } catch (const FieldError& e) {
    throw FieldError(e.issue().Under("model.library"));
  }
}

}  // namespace

SparseLearner::SparseLearner(const SessionConfig& config)
    : config_(config),
      library_(BuildLibrary(config)),
      stats_(&library_, config.state_dim(), config.dt, config.refit.window,
             config.buffer_capacity) {}

void SparseLearner::Retire(const ReplayBuffer& buffer, int64_t incoming) {
  stats_.Retire(buffer, incoming);
}

void SparseLearner::Admit(const ReplayBuffer& buffer, std::span<const Transition> batch) {
  stats_.Admit(buffer, static_cast<int64_t>(batch.size()));
}

ModelSnapshot::Fitted SparseLearner::Fit(const ReplayBuffer& buffer, int64_t window) {
  const ModelKind kind = config_.model.kind;
  const bool ls = kind == ModelKind::kLs;
  // The statistics' window when it is the one asked for and the Gram rule allows it (see
  // optimizer/gram_stlsq.hpp); else the exact fit on the window's data.
  std::optional<FitResult> fit;
  const int64_t effective = window > 0 ? std::min(window, buffer.capacity()) : buffer.capacity();
  if (effective == stats_.window()) {
    fit = ls ? TryFitRidgeGram(stats_.stats(), config_.model.ridge, stats_.drift())
             : TryFitStlsqGram(stats_.stats(), config_.model.stlsq, stats_.drift());
  }
  if (!fit) {
    const TransitionBatch data = buffer.Recent(window);
    Eigen::MatrixXd theta;
    library_.Evaluate(data.x, data.u, &theta);
    const Eigen::MatrixXd xdot = (data.x_next - data.x) / config_.dt;
    fit = ls ? FitRidge(theta, xdot, config_.model.ridge)
             : FitStlsq(theta, xdot, config_.model.stlsq);
  }
  std::vector<std::string> equations =
      FormatEquations(fit->coefficients, library_.names(), config_.state_names);
  return std::make_shared<const SparseModel>(kind, library_, config_.state_dim(),
                                             config_.action_dim(), std::move(*fit),
                                             std::move(equations));
}

void SparseLearner::Restore(const ReplayBuffer& buffer, const ModelSnapshot* /*current*/) {
  if (!buffer.empty()) stats_.Rebuild(buffer);
}

}  // namespace sindyrl
