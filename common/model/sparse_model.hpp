#pragma once
// ẋ = Θ(x, u)·Ξᵀ: the model that STLSQ ("sindy") and ridge ("ls") fits produce, with the
// fit's statistics and its equations as PySINDy prints them.

#include <string>
#include <vector>

#include "library/feature_library.hpp"
#include "model/dynamics_model.hpp"
#include "model/model_kind.hpp"
#include "optimizer/stlsq.hpp"

namespace sindyrl {

class SparseModel : public DynamicsModel {
 public:
  // kind: sindy or ls. fit.coefficients: nx × library.size(). equations: one line per state.
  SparseModel(ModelKind kind, FeatureLibrary library, int state_dim, int action_dim, FitResult fit,
              std::vector<std::string> equations = {});

  std::string kind() const override { return ModelKindName(kind_); }
  ModelKind model_kind() const { return kind_; }
  int state_dim() const override { return state_dim_; }
  int action_dim() const override { return action_dim_; }
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::MatrixXd* xdot, ModelScratch* scratch) const override;

  const FeatureLibrary& library() const { return library_; }
  const std::vector<std::string>& features() const { return features_; }
  const std::vector<std::string>& equations() const { return equations_; }
  const Eigen::MatrixXd& coefficients() const { return fit_.coefficients; }
  const FitResult& fit() const { return fit_; }

 private:
  ModelKind kind_;
  FeatureLibrary library_;
  int state_dim_;
  int action_dim_;
  FitResult fit_;
  std::vector<std::string> features_;
  std::vector<std::string> equations_;
  Eigen::MatrixXd xi_t_;  // coefficientsᵀ (p × nx), so Θ·Ξᵀ is one GEMM
};

}  // namespace sindyrl
