#pragma once
// model.form mass_matrix (kinds sindy and ls): M(q)·ẇ = r(q, w, u) over the session's
// mechanics (mechanics/mass_matrix_fit.hpp), regressing the configured derivative target with
// the configured forgetting. Keeps the running statistics of the form's distinct columns
// (MassMatrixColumns) over the configured refit window, as the explicit form keeps its
// library's, so a refit of that window solves each row on its submatrix; another window, a row
// the Gram conditions refuse, and an ensemble (its bagged members need rows) fit on the
// window's data. A fit the det-M guard refuses throws Error(kNotReady) with the reason; the session
// keeps its previous model.

#include <optional>

#include "learner/learner.hpp"
#include "mechanics/mass_matrix_fit.hpp"
#include "replay/fit_rows.hpp"
#include "replay/window_stats.hpp"

namespace sindyrl {

// The statistics a mass-matrix learner keeps: MassMatrixColumns at the points of `rows`
// (replay/fit_rows.hpp), with its weights, over the configuration's refit window.
WindowStats MassMatrixWindowStats(const SessionConfig& config, MassMatrixBasisPtr basis,
                                  const FitRows& rows);

class MassMatrixLearner final : public Learner {
 public:
  explicit MassMatrixLearner(const SessionConfig& config);

  bool has_model() const override { return true; }
  int64_t min_fit_samples() const override { return basis_->row_columns(); }
  std::string min_fit_note() const override {
    return " (one per column of a velocity row's regression)";
  }
  void Retire(const ReplayBuffer& buffer, int64_t incoming) override;
  void Admit(const ReplayBuffer& buffer, std::span<const Transition> batch) override;
  ModelSnapshot::Fitted Fit(const ReplayBuffer& buffer, const FitRequest& request) override;
  void Restore(const ReplayBuffer& buffer, const ModelSnapshot* current) override;

  std::shared_ptr<const MassMatrixBasis> mass_matrix_basis() const override { return basis_; }

 private:
  const SessionConfig& config_;  // the session's, which outlives its learner
  MassMatrixBasisPtr basis_;
  FitRows rows_;
  std::optional<WindowStats> stats_;  // none for an ensemble, which never solves from them
};

}  // namespace sindyrl
