#pragma once
// Θ(x, u)·Ξᵀ: the model that STLSQ ("sindy") and ridge ("ls") fits produce, continuous
// (ẋ = Θ·Ξᵀ) or discrete (x_{k+1} = Θ(x_k, u_k)·Ξᵀ), optionally an ensemble whose members share
// the library, each with its own Ξ (the aggregate Ξ is fit.coefficients); with the fit's
// statistics and its equations as PySINDy prints them.

#include <memory>
#include <string>
#include <vector>

#include "library/feature_library.hpp"
#include "model/dynamics_model.hpp"
#include "model/kernel_form.hpp"
#include "model/model_kind.hpp"
#include "model/sparse_program.hpp"
#include "optimizer/stlsq.hpp"

namespace sindyrl {

class SparseModel : public DynamicsModel {
 public:
  // kind: sindy or ls. fit.coefficients: nx × library.size(); so is each member's. equations:
  // one line per state.
  SparseModel(ModelKind kind, FeatureLibrary library, int state_dim, int action_dim, FitResult fit,
              std::vector<std::string> equations = {}, ModelTime time = ModelTime::kContinuous,
              std::vector<Eigen::MatrixXd> members = {});

  std::string kind() const override { return ModelKindName(kind_); }
  ModelKind model_kind() const { return kind_; }
  int state_dim() const override { return state_dim_; }
  int action_dim() const override { return action_dim_; }
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::MatrixXd* xdot, ModelScratch* scratch) const override;
  ModelTime time() const override { return time_; }
  // Ξ·∂Θ/∂(x, u): the library's exact term derivatives through this model's coefficients.
  void Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t, Eigen::MatrixXd* a,
                Eigen::MatrixXd* b) const override;
  int ensemble_size() const override { return static_cast<int>(members_.size()); }
  const DynamicsModel& member(int m) const override;

  const FeatureLibrary& library() const { return library_; }
  const std::vector<std::string>& features() const { return features_; }
  const std::vector<std::string>& equations() const { return equations_; }
  const Eigen::MatrixXd& coefficients() const { return fit_.coefficients; }
  const FitResult& fit() const { return fit_; }
  const SparseModel& sparse_member(int m) const { return *members_.at(static_cast<size_t>(m)); }

  // The fused rollout kernel's forms, compiled once: this Ξ; every member's Ξ over the terms any
  // member uses, with the members' coefficients as a table (SparseProgram's layout).
  const SparseProgram& program() const { return program_; }
  const SparseProgram& union_program() const { return union_program_; }
  const std::vector<double>& member_table() const { return member_table_; }
  const KernelForm* kernel_form() const override { return &form_; }
  SparseModel(const SparseModel&) = delete;  // form_ points into this model
  SparseModel& operator=(const SparseModel&) = delete;

 private:
  ModelKind kind_;
  FeatureLibrary library_;
  int state_dim_;
  int action_dim_;
  FitResult fit_;
  std::vector<std::string> features_;
  std::vector<std::string> equations_;
  ModelTime time_;
  Eigen::MatrixXd xi_t_;  // coefficientsᵀ (p × nx), so Θ·Ξᵀ is one GEMM
  std::vector<std::shared_ptr<const SparseModel>> members_;
  SparseProgram program_;
  SparseProgram union_program_;
  std::vector<double> member_table_;
  KernelForm form_;
};

}  // namespace sindyrl
