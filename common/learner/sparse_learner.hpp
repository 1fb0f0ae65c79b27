#pragma once
// model.kind sindy (STLSQ) and ls (ridge) on the session's feature library, regressing the
// configured derivative target with the configured forgetting (replay/fit_rows.hpp). Keeps the
// running statistics of the configured refit window, so a refit of that window is a p × p
// solve when the Gram rule allows it (optimizer/gram_stlsq.hpp), else the exact fit on the
// window's data. An ensemble (model.ensemble) always fits on the data: its members need rows.

#include <memory>

#include "learner/learner.hpp"
#include "library/feature_library.hpp"
#include "replay/fit_rows.hpp"
#include "replay/window_stats.hpp"

namespace sindyrl {

class SparseLearner final : public Learner {
 public:
  // Builds the library now: a bad term throws FieldError "model.library.terms[i] ...".
  explicit SparseLearner(const SessionConfig& config);

  bool has_model() const override { return true; }
  int64_t min_fit_samples() const override { return library_.size(); }
  std::string min_fit_note() const override { return " (one per library feature)"; }
  void Retire(const ReplayBuffer& buffer, int64_t incoming) override;
  void Admit(const ReplayBuffer& buffer, std::span<const Transition> batch) override;
  ModelSnapshot::Fitted Fit(const ReplayBuffer& buffer, const FitRequest& request) override;
  void Restore(const ReplayBuffer& buffer, const ModelSnapshot* current) override;

  const FeatureLibrary* library() const override { return &library_; }
  // The equations of coefficients in this session's terms (continuous or discrete lines).
  std::vector<std::string> Equations(const Eigen::MatrixXd& coefficients) const;

 private:
  FitResult FitOne(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y) const;

  const SessionConfig& config_;  // the session's, which outlives its learner
  FeatureLibrary library_;
  FitRows rows_;
  WindowStats stats_;
};

}  // namespace sindyrl
