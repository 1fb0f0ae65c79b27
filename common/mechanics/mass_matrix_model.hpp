#pragma once
// A mass-matrix model M(q)·ẇ = r(q, w, u) (model.form "mass_matrix", kinds sindy and ls), with
// the exact kinematic rows (mass_matrix_basis.hpp). M_ij = δ_ij + Σₖ a_ijk·φₖ(q) (a_ii = 0:
// the fixed diagonal), r = Ξ_v·ψ. Derivative solves the nv × nv system per row; Jacobian is
// exact: ∂ẇ = M⁻¹·(∂r − ∂M·ẇ), with the kinematic rows' own derivatives.

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "mechanics/mass_matrix_basis.hpp"
#include "model/dynamics_model.hpp"
#include "model/kernel_form.hpp"
#include "model/model_kind.hpp"
#include "optimizer/stlsq.hpp"

namespace sindyrl {

class MassMatrixModel : public DynamicsModel {
 public:
  // mass: nv × (nv·K), row i's block j (columns j·K … j·K + K − 1) is a_ij, block i zero.
  // fit.coefficients: nx × |ψ|, the right-hand side of every state (kinematic rows exact).
  // members: an ensemble's (model.ensemble), each on the same basis; this model is their
  // aggregate.
  MassMatrixModel(ModelKind kind, MassMatrixBasisPtr basis, Eigen::MatrixXd mass, FitResult fit,
                  std::vector<std::shared_ptr<const MassMatrixModel>> members = {});

  std::string kind() const override { return ModelKindName(kind_); }
  ModelKind model_kind() const { return kind_; }
  int state_dim() const override { return basis_->state_dim(); }
  int action_dim() const override { return basis_->action_dim(); }
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::MatrixXd* xdot, ModelScratch* scratch) const override;
  void Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t, Eigen::MatrixXd* a,
                Eigen::MatrixXd* b) const override;

  int ensemble_size() const override { return static_cast<int>(members_.size()); }
  const DynamicsModel& member(int m) const override;
  const MassMatrixModel& mass_member(int m) const { return *members_.at(static_cast<size_t>(m)); }

  const MassMatrixBasis& basis() const { return *basis_; }
  const MassMatrixBasisPtr& basis_ptr() const { return basis_; }
  const Eigen::MatrixXd& mass_coefficients() const { return mass_; }
  const Eigen::MatrixXd& coefficients() const { return fit_.coefficients; }
  const FitResult& fit() const { return fit_; }
  std::vector<std::string> features() const { return basis_->force().names(); }
  // One line per state: "(x_dot)' + 0.125 cos_th (thdot)' = 0.995 u + -0.103 x_dot + ...".
  const std::vector<std::string>& equations() const { return equations_; }
  // Per velocity row: its left-hand terms ("(x_dot)'" first, fixed at 1, then ẇⱼ·φₖ for
  // j ≠ i in (j, k) order) and their coefficients.
  std::vector<std::string> lhs_names(int row) const;
  Eigen::RowVectorXd lhs_coefficients(int row) const;

  // M(q) (nv × nv) at each φ row: phi is n × K; out[r] row-major nv·nv values.
  Eigen::MatrixXd MassMatrices(const Eigen::MatrixXd& phi) const;
  // det M at every point of a grid of `points` per angle over the angle torus (one point when
  // there is no angle): the smallest and the largest.
  std::pair<double, double> DetRange(int points = 16) const;

  // The fused kernel's programs (r's and M's nonzero terms over ψ, whose first K terms are φ;
  // the kernel solves M·ẇ = r by Cramer's rule), for nv ≤ kKernelMaxVelocities; nullptr beyond
  // (the generic path's LU).
  const KernelForm* kernel_form() const override { return form_.program ? &form_ : nullptr; }
  MassMatrixModel(const MassMatrixModel&) = delete;
  MassMatrixModel& operator=(const MassMatrixModel&) = delete;

 private:
  ModelKind kind_;
  MassMatrixBasisPtr basis_;
  Eigen::MatrixXd mass_;
  FitResult fit_;
  Eigen::MatrixXd mass_t_;   // (K) × (nv·nv): column i·nv + j is a_ij, so Φ·mass_t_ is M
  Eigen::MatrixXd force_t_;  // |ψ| × nv: the velocity rows of Ξ, transposed
  std::vector<std::string> equations_;
  std::vector<std::shared_ptr<const MassMatrixModel>> members_;

  // (nx + nv²) × |ψ|: every state's right-hand side, then M's entries row-major (SparseProgram).
  Eigen::MatrixXd StackedCoefficients() const;
  void CompileKernelForm();
  SparseProgram program_;
  SparseProgram union_program_;
  std::vector<double> member_table_;
  KernelForm form_;
};

// The equation of one row as the mass-matrix form prints it (rint(c·10³) = 0 dropped, "%.3f
// name" joined by " + "): lhs terms after "(name)'", then " = ", then the rhs ("0.000" empty).
std::string FormatImplicitEquation(const std::string& target, const Eigen::RowVectorXd& lhs,
                                   const std::vector<std::string>& lhs_names,
                                   const Eigen::RowVectorXd& rhs,
                                   const std::vector<std::string>& rhs_names);

}  // namespace sindyrl
