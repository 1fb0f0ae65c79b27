#pragma once
// model.form mass_matrix (kinds sindy and ls): M(q)·ẇ = r(q, w, u) over the session's
// mechanics (mechanics/mass_matrix_fit.hpp), regressing the configured derivative target with
// the configured forgetting. Every fit is on the window's data: the rows' regressors hold the
// targets (−ẇⱼ·φₖ), so there are no running statistics to keep. A fit the det-M guard refuses
// throws Error(kNotReady) with the reason; the session keeps its previous model.

#include "learner/learner.hpp"
#include "mechanics/mass_matrix_fit.hpp"
#include "replay/fit_rows.hpp"

namespace sindyrl {

class MassMatrixLearner final : public Learner {
 public:
  explicit MassMatrixLearner(const SessionConfig& config);

  bool has_model() const override { return true; }
  int64_t min_fit_samples() const override { return basis_->row_columns(); }
  std::string min_fit_note() const override {
    return " (one per column of a velocity row's regression)";
  }
  void Admit(const ReplayBuffer&, std::span<const Transition>) override {}
  ModelSnapshot::Fitted Fit(const ReplayBuffer& buffer, const FitRequest& request) override;
  void Restore(const ReplayBuffer&, const ModelSnapshot*) override {}

  std::shared_ptr<const MassMatrixBasis> mass_matrix_basis() const override { return basis_; }

 private:
  const SessionConfig& config_;  // the session's, which outlives its learner
  MassMatrixBasisPtr basis_;
  FitRows rows_;
};

}  // namespace sindyrl
