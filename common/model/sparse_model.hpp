#pragma once
// ẋ = Θ(x, u)·Ξᵀ: the model that STLSQ ("sindy") and ridge ("ls") fits produce.

#include "library/feature_library.hpp"
#include "model/dynamics_model.hpp"
#include "optimizer/stlsq.hpp"

namespace sindyrl {

class SparseModel : public DynamicsModel {
 public:
  // kind: "sindy" or "ls". coefficients: nx × library.size().
  SparseModel(std::string kind, FeatureLibrary library, int state_dim, int action_dim,
              FitResult fit);

  std::string kind() const override { return kind_; }
  int state_dim() const override { return state_dim_; }
  int action_dim() const override { return action_dim_; }
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::MatrixXd* xdot, ModelScratch* scratch) const override;

  const FeatureLibrary& library() const { return library_; }
  const Eigen::MatrixXd& coefficients() const { return fit_.coefficients; }
  const FitResult& fit() const { return fit_; }

 private:
  std::string kind_;
  FeatureLibrary library_;
  int state_dim_;
  int action_dim_;
  FitResult fit_;
  Eigen::MatrixXd xi_t_;  // coefficientsᵀ (p × nx), so Θ·Ξᵀ is one GEMM
};

}  // namespace sindyrl
