#include "mechanics/mass_matrix_model.hpp"

#include <cmath>
#include <cstdio>

#include "core/error.hpp"

namespace sindyrl {
namespace {

// ẇ = M⁻¹·r per row; m holds each row's M row-major. Fixed sizes for the small systems
// mechanics has (no allocation per row), a dynamic LU beyond.
template <int N>
void SolveRows(const Eigen::MatrixXd& m, const Eigen::MatrixXd& r, Eigen::MatrixXd* wdot) {
  using Mat = Eigen::Matrix<double, N, N, Eigen::RowMajor>;
  using Vec = Eigen::Matrix<double, N, 1>;
  for (Eigen::Index row = 0; row < m.rows(); ++row) {
    Mat a;
    Vec rhs;
    for (int i = 0; i < N; ++i) {
      for (int j = 0; j < N; ++j) a(i, j) = m(row, i * N + j);
      rhs(i) = r(row, i);
    }
    wdot->row(row) = a.partialPivLu().solve(rhs).transpose();
  }
}

void SolveRowsDynamic(int nv, const Eigen::MatrixXd& m, const Eigen::MatrixXd& r,
                      Eigen::MatrixXd* wdot) {
  for (Eigen::Index row = 0; row < m.rows(); ++row) {
    Eigen::MatrixXd a(nv, nv);
    for (int i = 0; i < nv; ++i) {
      for (int j = 0; j < nv; ++j) a(i, j) = m(row, i * nv + j);
    }
    wdot->row(row) = a.partialPivLu().solve(r.row(row).transpose()).transpose();
  }
}

bool Printed(double c) { return std::rint(c * 1e3) != 0.0; }

std::string TermText(double c, const std::string& name) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f", c);
  return name == "1" ? std::string(buf) : std::string(buf) + " " + name;
}

}  // namespace

std::string FormatImplicitEquation(const std::string& target, const Eigen::RowVectorXd& lhs,
                                   const std::vector<std::string>& lhs_names,
                                   const Eigen::RowVectorXd& rhs,
                                   const std::vector<std::string>& rhs_names) {
  std::string out = "(" + target + ")'";
  for (Eigen::Index k = 0; k < lhs.size(); ++k) {
    if (Printed(lhs(k))) out += " + " + TermText(lhs(k), lhs_names[static_cast<size_t>(k)]);
  }
  out += " =";
  bool any = false;
  for (Eigen::Index k = 0; k < rhs.size(); ++k) {
    if (!Printed(rhs(k))) continue;
    out += (any ? " + " : " ") + TermText(rhs(k), rhs_names[static_cast<size_t>(k)]);
    any = true;
  }
  return any ? out : out + " 0.000";
}

MassMatrixModel::MassMatrixModel(ModelKind kind, MassMatrixBasisPtr basis, Eigen::MatrixXd mass,
                                 FitResult fit,
                                 std::vector<std::shared_ptr<const MassMatrixModel>> members)
    : kind_(kind),
      basis_(std::move(basis)),
      mass_(std::move(mass)),
      fit_(std::move(fit)),
      members_(std::move(members)) {
  const int nv = basis_->nv(), k = basis_->trig_size();
  if (mass_.rows() != nv || mass_.cols() != nv * k ||
      fit_.coefficients.rows() != basis_->state_dim() ||
      fit_.coefficients.cols() != basis_->force_size()) {
    throw Error(ErrorCode::kInternal, "MassMatrixModel: coefficients do not fit the basis");
  }
  mass_t_.setZero(k, nv * nv);
  for (int i = 0; i < nv; ++i) {
    for (int j = 0; j < nv; ++j) {
      if (j == i) {
        mass_t_(0, i * nv + j) = 1.0;  // the fixed diagonal
      } else {
        mass_t_.col(i * nv + j) = mass_.row(i).segment(j * k, k).transpose();
      }
    }
  }
  force_t_.resize(basis_->force_size(), nv);
  for (int i = 0; i < nv; ++i) force_t_.col(i) = fit_.coefficients.row(basis_->velocity(i));

  const std::vector<std::string> rhs_names = features();
  const std::vector<std::string>& names = basis_->state_names();
  std::vector<int> row_of(names.size(), -1);
  for (int i = 0; i < nv; ++i) row_of[static_cast<size_t>(basis_->velocity(i))] = i;
  for (size_t s = 0; s < names.size(); ++s) {
    const Eigen::RowVectorXd rhs = fit_.coefficients.row(static_cast<Eigen::Index>(s));
    if (row_of[s] < 0) {
      equations_.push_back(FormatImplicitEquation(names[s], {}, {}, rhs, rhs_names));
      continue;
    }
    // The fixed "(w_i)'" stands first in lhs_names; the line starts with it already.
    const std::vector<std::string> l = lhs_names(row_of[s]);
    const Eigen::RowVectorXd c = lhs_coefficients(row_of[s]);
    equations_.push_back(FormatImplicitEquation(names[s], c.tail(c.size() - 1),
                                                std::vector<std::string>(l.begin() + 1, l.end()),
                                                rhs, rhs_names));
  }
  CompileKernelForm();
}

Eigen::MatrixXd MassMatrixModel::StackedCoefficients() const {
  const int nx = state_dim(), nv = basis_->nv(), k = basis_->trig_size();
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(nx + nv * nv, basis_->force_size());
  c.topRows(nx) = fit_.coefficients;
  // ψ's first K terms are φ·1 (mass_matrix_basis.hpp), so M's entries read over ψ too.
  c.block(nx, 0, nv * nv, k) = mass_t_.transpose();
  return c;
}

void MassMatrixModel::CompileKernelForm() {
  const int nv = basis_->nv();
  if (nv > kKernelMaxVelocities) return;
  std::vector<int32_t> velocities;
  for (int i = 0; i < nv; ++i) velocities.push_back(basis_->velocity(i));
  program_ = CompileSolvedProgram(basis_->force(), StackedCoefficients(), state_dim(), action_dim(),
                                  velocities);
  form_.program = &program_;
  if (members_.empty()) return;
  std::vector<Eigen::MatrixXd> stacked;
  for (const auto& m : members_) {
    stacked.push_back(m->StackedCoefficients());
    form_.members.push_back(&m->program_);
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm =
        stacked.back();
    member_table_.insert(member_table_.end(), rm.data(), rm.data() + rm.size());
  }
  union_program_ =
      CompileUnionProgram(basis_->force(), stacked, state_dim(), action_dim(), velocities);
  form_.union_program = &union_program_;
  form_.member_table = &member_table_;
}

const DynamicsModel& MassMatrixModel::member(int m) const {
  if (m < 0 || m >= ensemble_size()) return DynamicsModel::member(m);
  return *members_[static_cast<size_t>(m)];
}

std::vector<std::string> MassMatrixModel::lhs_names(int row) const {
  std::vector<std::string> out{basis_->lhs_name(row, 0)};
  for (int j = 0; j < basis_->nv(); ++j) {
    if (j == row) continue;
    for (int k = 0; k < basis_->trig_size(); ++k) out.push_back(basis_->lhs_name(j, k));
  }
  return out;
}

Eigen::RowVectorXd MassMatrixModel::lhs_coefficients(int row) const {
  const int nv = basis_->nv(), k = basis_->trig_size();
  Eigen::RowVectorXd out(1 + (nv - 1) * k);
  out(0) = 1.0;
  Eigen::Index at = 1;
  for (int j = 0; j < nv; ++j) {
    if (j == row) continue;
    out.segment(at, k) = mass_.row(row).segment(j * k, k);
    at += k;
  }
  return out;
}

Eigen::MatrixXd MassMatrixModel::MassMatrices(const Eigen::MatrixXd& phi) const {
  return phi * mass_t_;
}

void MassMatrixModel::Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double /*t*/,
                                 Eigen::MatrixXd* xdot, ModelScratch* scratch) const {
  if (scratch->buffers.size() < 5) scratch->buffers.resize(5);
  Eigen::MatrixXd& phi = scratch->buffers[0];
  Eigen::MatrixXd& psi = scratch->buffers[1];
  Eigen::MatrixXd& r = scratch->buffers[2];
  Eigen::MatrixXd& m = scratch->buffers[3];
  Eigen::MatrixXd& wdot = scratch->buffers[4];
  basis_->trig().Evaluate(x, u, &phi);
  basis_->force().Evaluate(x, u, &psi);
  r.noalias() = psi * force_t_;
  m.noalias() = phi * mass_t_;
  const int nv = basis_->nv();
  wdot.resize(x.rows(), nv);
  switch (nv) {
    case 1:
      wdot = r.array() / m.array();
      break;
    case 2:
      SolveRows<2>(m, r, &wdot);
      break;
    case 3:
      SolveRows<3>(m, r, &wdot);
      break;
    case 4:
      SolveRows<4>(m, r, &wdot);
      break;
    default:
      SolveRowsDynamic(nv, m, r, &wdot);
  }
  xdot->resize(x.rows(), x.cols());
  basis_->Kinematics(x, xdot);
  for (int i = 0; i < nv; ++i) xdot->col(basis_->velocity(i)) = wdot.col(i);
}

void MassMatrixModel::Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double /*t*/,
                               Eigen::MatrixXd* a, Eigen::MatrixXd* b) const {
  const int nx = state_dim(), nu = action_dim(), nv = basis_->nv(), k = basis_->trig_size();
  if (x.size() != nx || u.size() != nu) {
    throw Error(ErrorCode::kInternal, "MassMatrixModel::Jacobian: x or u does not fit the model");
  }
  Eigen::VectorXd z(nx + nu);
  z << x, u;
  const Eigen::VectorXd phi = basis_->trig().EvaluatePoint(z);
  const Eigen::VectorXd psi = basis_->force().EvaluatePoint(z);
  const Eigen::RowVectorXd flat = phi.transpose() * mass_t_;
  const Eigen::MatrixXd m = flat.reshaped<Eigen::RowMajor>(nv, nv);
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(m);
  const Eigen::VectorXd wdot = lu.solve(force_t_.transpose() * psi);
  // ∂(M·ẇ)ᵢ with ẇ held = Σⱼ ẇⱼ·∂M_ij = (Σⱼ ẇⱼ·a_ij)ᵀ·∂φ.
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(nv, k);
  for (int i = 0; i < nv; ++i) {
    for (int j = 0; j < nv; ++j) {
      if (j != i) g.row(i) += wdot(j) * mass_.row(i).segment(j * k, k);
    }
  }
  const Eigen::MatrixXd dw =
      lu.solve(force_t_.transpose() * basis_->force().Jacobian(z) - g * basis_->trig().Jacobian(z));
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(nx, nx + nu);
  for (int i = 0; i < nv; ++i) {
    const int v = basis_->velocity(i);
    j.row(v) = dw.row(i);
    const Coordinate& c = basis_->mechanics().coordinates[static_cast<size_t>(i)];
    if (!c.angle) {
      j(c.index, v) = 1.0;
      continue;
    }
    const int ci = c.angle->cos_index, si = c.angle->sin_index;
    j(ci, si) = -x(v);  // (cos)' = −sin·w
    j(ci, v) = -x(si);
    j(si, ci) = x(v);  // (sin)' = cos·w
    j(si, v) = x(ci);
  }
  *a = j.leftCols(nx);
  *b = j.rightCols(nu);
}

std::pair<double, double> MassMatrixModel::DetRange(int points) const {
  const std::vector<AnglePair> pairs = basis_->mechanics().angle_pairs();
  const int na = static_cast<int>(pairs.size()), nv = basis_->nv();
  Eigen::Index total = 1;
  for (int a = 0; a < na; ++a) total *= points;
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(total, state_dim());
  for (Eigen::Index p = 0; p < total; ++p) {
    Eigen::Index rest = p;
    for (const AnglePair& pair : pairs) {
      const double th = 2.0 * M_PI * static_cast<double>(rest % points) / points;
      rest /= points;
      x(p, pair.cos_index) = std::cos(th);
      x(p, pair.sin_index) = std::sin(th);
    }
  }
  Eigen::MatrixXd phi;
  basis_->trig().Evaluate(x, Eigen::MatrixXd::Zero(total, action_dim()), &phi);
  const Eigen::MatrixXd flat = MassMatrices(phi);
  double lo = INFINITY, hi = -INFINITY;
  for (Eigen::Index p = 0; p < total; ++p) {
    Eigen::MatrixXd m(nv, nv);
    for (int i = 0; i < nv; ++i) {
      for (int j = 0; j < nv; ++j) m(i, j) = flat(p, i * nv + j);
    }
    const double d = m.determinant();
    if (!std::isfinite(d)) return {NAN, NAN};
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  return {lo, hi};
}

}  // namespace sindyrl
