#include "model/sparse_model.hpp"

#include "core/error.hpp"

namespace sindyrl {

const DynamicsModel& DynamicsModel::member(int m) const {
  throw Error(ErrorCode::kInternal,
              "DynamicsModel::member(" + std::to_string(m) + "): not an ensemble");
}

void DynamicsModel::Jacobian(const Eigen::VectorXd& /*x*/, const Eigen::VectorXd& /*u*/,
                             double /*t*/, Eigen::MatrixXd* /*a*/, Eigen::MatrixXd* /*b*/) const {
  throw Error(ErrorCode::kInternal, "a " + kind() + " model has no exact derivatives");
}

SparseModel::SparseModel(ModelKind kind, FeatureLibrary library, int state_dim, int action_dim,
                         FitResult fit, std::vector<std::string> equations, ModelTime time,
                         std::vector<Eigen::MatrixXd> members)
    : kind_(kind),
      library_(std::move(library)),
      state_dim_(state_dim),
      action_dim_(action_dim),
      fit_(std::move(fit)),
      features_(library_.names()),
      equations_(std::move(equations)),
      time_(time),
      xi_t_(fit_.coefficients.transpose()) {
  program_ = CompileSparseProgram(library_, fit_.coefficients, state_dim_, action_dim_);
  form_.program = &program_;
  if (members.empty()) return;
  const size_t stride = static_cast<size_t>(state_dim_) * static_cast<size_t>(library_.size());
  member_table_.reserve(members.size() * stride);
  for (const Eigen::MatrixXd& c : members) {
    FitResult f;
    f.coefficients = c;
    f.support = (c.array() != 0.0).matrix();
    f.nonzero = static_cast<int>(f.support.count());
    f.rmse = Eigen::VectorXd::Zero(state_dim_);
    members_.push_back(std::make_shared<const SparseModel>(
        kind_, library_, state_dim_, action_dim_, std::move(f), std::vector<std::string>{}, time_));
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = c;
    member_table_.insert(member_table_.end(), rm.data(), rm.data() + rm.size());
  }
  union_program_ = CompileUnionProgram(library_, members, state_dim_, action_dim_);
  for (const auto& m : members_) form_.members.push_back(&m->program());
  form_.union_program = &union_program_;
  form_.member_table = &member_table_;
}

const DynamicsModel& SparseModel::member(int m) const {
  if (m < 0 || m >= ensemble_size()) return DynamicsModel::member(m);
  return *members_[static_cast<size_t>(m)];
}

void SparseModel::Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double /*t*/,
                             Eigen::MatrixXd* xdot, ModelScratch* scratch) const {
  if (scratch->buffers.empty()) scratch->buffers.resize(1);
  Eigen::MatrixXd& theta = scratch->buffers[0];
  library_.Evaluate(x, u, &theta);
  xdot->noalias() = theta * xi_t_;
}

void SparseModel::Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double /*t*/,
                           Eigen::MatrixXd* a, Eigen::MatrixXd* b) const {
  if (x.size() != state_dim_ || u.size() != action_dim_) {
    throw Error(ErrorCode::kInternal, "SparseModel::Jacobian: x or u does not fit the model");
  }
  Eigen::VectorXd z(state_dim_ + action_dim_);
  z << x, u;
  const Eigen::MatrixXd j = fit_.coefficients * library_.Jacobian(z);
  *a = j.leftCols(state_dim_);
  *b = j.rightCols(action_dim_);
}

}  // namespace sindyrl
