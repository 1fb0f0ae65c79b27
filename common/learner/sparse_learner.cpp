#include "learner/sparse_learner.hpp"

#include <algorithm>
#include <optional>

#include "optimizer/ensemble.hpp"
#include "optimizer/gram_stlsq.hpp"

namespace sindyrl {
namespace {

// An ensemble's draws are seeded by the session's seed and the fit's version, so each refit
// draws afresh and a replayed session draws the same.
constexpr uint64_t kEnsembleSalt = 0x6a09e667f3bcc909ULL;

FeatureLibrary BuildLibrary(const SessionConfig& c) {
  try {
    return FeatureLibrary(c.model.library, c.variable_names(), c.angles);
  } catch (const FieldError& e) {
    throw FieldError(e.issue().Under("model.library"));
  }
}

}  // namespace

SparseLearner::SparseLearner(const SessionConfig& config)
    : config_(config),
      library_(BuildLibrary(config)),
      rows_(config.fit_rows(&library_)),
      stats_(rows_, config.state_dim(), config.refit.window, config.buffer_capacity) {}

void SparseLearner::Retire(const ReplayBuffer& buffer, int64_t incoming) {
  stats_.Retire(buffer, incoming);
}

void SparseLearner::Admit(const ReplayBuffer& buffer, std::span<const Transition> batch) {
  stats_.Admit(buffer, static_cast<int64_t>(batch.size()));
}

std::vector<std::string> SparseLearner::Equations(const Eigen::MatrixXd& coefficients) const {
  if (config_.model.derivative != DerivativeTarget::kDiscrete) {
    return FormatEquations(coefficients, library_.names(), config_.state_names);
  }
  std::vector<std::string> at_k = library_.variable_names();
  for (std::string& n : at_k) n += "[k]";
  return FormatEquations(coefficients, library_.names(at_k), config_.state_names, 3,
                         EquationForm::kDiscrete);
}

FitResult SparseLearner::FitOne(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y) const {
  return config_.model.kind == ModelKind::kLs ? FitRidge(theta, y, config_.model.ridge)
                                              : FitStlsq(theta, y, config_.model.stlsq);
}

ModelSnapshot::Fitted SparseLearner::Fit(const ReplayBuffer& buffer, const FitRequest& request) {
  const ModelKind kind = config_.model.kind;
  const bool ls = kind == ModelKind::kLs;
  const ModelTime time = config_.model.derivative == DerivativeTarget::kDiscrete
                             ? ModelTime::kDiscrete
                             : ModelTime::kContinuous;
  const std::optional<EnsembleOptions>& ensemble = config_.model.ensemble;
  if (request.draws && !ensemble) {
    ThrowInvalid("ensemble applies to an ensemble's refit; this session has no model.ensemble");
  }
  std::optional<FitResult> fit;
  std::vector<Eigen::MatrixXd> members;
  if (ensemble) {
    const TransitionBatch data = buffer.Recent(request.window);
    Eigen::MatrixXd theta, y;
    rows_.BuildWeighted(data, &theta, &y);
    Rng rng(ensemble->seed ^ (kEnsembleSalt * static_cast<uint64_t>(request.version)));
    EnsembleFit e = FitEnsemble(
        theta, y, *ensemble,
        [this](const Eigen::MatrixXd& t, const Eigen::MatrixXd& yy) { return FitOne(t, yy); }, &rng,
        request.draws);
    fit = std::move(e.aggregate);
    members = std::move(e.members);
  } else {
    // The statistics' window when it is the one asked for and the Gram rule allows it (see
    // optimizer/gram_stlsq.hpp); else the exact fit on the window's data.
    const int64_t effective =
        request.window > 0 ? std::min(request.window, buffer.capacity()) : buffer.capacity();
    if (effective == stats_.window()) {
      fit = ls ? TryFitRidgeGram(stats_.stats(), config_.model.ridge, stats_.drift())
               : TryFitStlsqGram(stats_.stats(), config_.model.stlsq, stats_.drift());
    }
    if (!fit) {
      const TransitionBatch data = buffer.Recent(request.window);
      Eigen::MatrixXd theta, y;
      rows_.BuildWeighted(data, &theta, &y);
      fit = FitOne(theta, y);
    }
  }
  std::vector<std::string> equations = Equations(fit->coefficients);
  return std::make_shared<const SparseModel>(kind, library_, config_.state_dim(),
                                             config_.action_dim(), std::move(*fit),
                                             std::move(equations), time, std::move(members));
}

void SparseLearner::Restore(const ReplayBuffer& buffer, const ModelSnapshot* /*current*/) {
  if (!buffer.empty()) stats_.Rebuild(buffer);
}

}  // namespace sindyrl
