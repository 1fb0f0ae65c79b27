#include "learner/mass_matrix_learner.hpp"

#include <algorithm>

namespace sindyrl {
namespace {

// The explicit form's salt (sparse_learner.cpp), so both forms draw alike.
constexpr uint64_t kEnsembleSalt = 0x6a09e667f3bcc909ULL;

// The basis indexes states by the mechanics: an unchecked configuration must not reach it.
MassMatrixBasisPtr BuildBasis(const SessionConfig& c) {
  if (Issue i = c.model.mechanics.Validate(c.state_names, c.angles)) {
    throw FieldError(i->Under("model.mechanics"));
  }
  return std::make_shared<const MassMatrixBasis>(c.model.mechanics, c.state_names, c.action_names);
}

}  // namespace

WindowStats MassMatrixWindowStats(const SessionConfig& config, MassMatrixBasisPtr basis,
                                  const FitRows& rows) {
  const int columns = MassMatrixColumnCount(*basis), nv = basis->nv();
  WindowStats::Columns build = [basis = std::move(basis), rows](const TransitionBatch& batch,
                                                                Eigen::MatrixXd* theta,
                                                                Eigen::MatrixXd* targets) {
    Eigen::MatrixXd points, y;
    rows.Points(batch, &points, &y);
    MassMatrixColumns(*basis, points, batch.u, y, theta, targets);
  };
  return WindowStats(rows, std::move(build), columns, nv, config.state_dim(), config.action_dim(),
                     config.refit.window, config.buffer_capacity);
}

MassMatrixLearner::MassMatrixLearner(const SessionConfig& config)
    : config_(config), basis_(BuildBasis(config)), rows_(config.fit_rows(&basis_->force())) {
  // An ensemble never solves from them: its bagged members need the rows.
  if (!config.model.ensemble) stats_.emplace(MassMatrixWindowStats(config, basis_, rows_));
}

void MassMatrixLearner::Retire(const ReplayBuffer& buffer, int64_t incoming) {
  if (stats_) stats_->Retire(buffer, incoming);
}

void MassMatrixLearner::Admit(const ReplayBuffer& buffer, std::span<const Transition> batch) {
  if (stats_) stats_->Admit(buffer, static_cast<int64_t>(batch.size()));
}

void MassMatrixLearner::Restore(const ReplayBuffer& buffer, const ModelSnapshot* /*current*/) {
  if (stats_ && !buffer.empty()) stats_->Rebuild(buffer);
}

ModelSnapshot::Fitted MassMatrixLearner::Fit(const ReplayBuffer& buffer,
                                             const FitRequest& request) {
  const std::optional<EnsembleOptions>& ensemble = config_.model.ensemble;
  if (request.draws && !ensemble) {
    ThrowInvalid("ensemble applies to an ensemble's refit; this session has no model.ensemble");
  }
  if (request.draws && !request.draws->features.empty()) {
    ThrowInvalid(
        "ensemble.features does not apply to model.form mass_matrix (its libraries are "
        "structured); give rows only");
  }
  const TransitionBatch data = buffer.Recent(request.window);
  Eigen::MatrixXd points, y;
  rows_.Points(data, &points, &y);
  Eigen::VectorXd weights;
  if (config_.refit.half_life) {
    const Eigen::Index n = points.rows();
    weights.resize(n);
    for (Eigen::Index i = 0; i < n; ++i) weights(i) = rows_.Weight(static_cast<double>(n - 1 - i));
  }
  MassMatrixFitOptions o;
  o.kind = config_.model.kind;
  o.stlsq = config_.model.stlsq;
  o.ridge = config_.model.ridge;
  if (!ensemble) {
    // The statistics' window when it is the one asked for (as the explicit form's learner).
    const int64_t effective =
        request.window > 0 ? std::min(request.window, buffer.capacity()) : buffer.capacity();
    if (stats_ && effective == stats_->window()) {
      return FitMassMatrixFromStats(basis_, stats_->stats(), stats_->drift(), points, data.u, y,
                                    weights, o);
    }
    return FitMassMatrix(basis_, points, data.u, y, weights, o);
  }
  // Seeded by the session's seed and the fit's version, as the explicit form's ensembles are.
  const int64_t n = points.rows();
  std::vector<std::vector<int64_t>> rows;
  if (request.draws && !request.draws->rows.empty()) {
    CheckGivenRows(*request.draws, *ensemble, n);
    rows = request.draws->rows;
  } else {
    Rng rng(ensemble->seed ^ (kEnsembleSalt * static_cast<uint64_t>(request.version)));
    for (int m = 0; m < ensemble->n_models; ++m) rows.push_back(DrawMemberRows(*ensemble, n, &rng));
  }
  return FitMassMatrixEnsemble(basis_, points, data.u, y, weights, o, rows, ensemble->aggregate);
}

}  // namespace sindyrl
