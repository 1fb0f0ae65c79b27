#include "model/sparse_model.hpp"

namespace sindyrl {

SparseModel::SparseModel(ModelKind kind, FeatureLibrary library, int state_dim, int action_dim,
                         FitResult fit, std::vector<std::string> equations)
    : kind_(kind),
      library_(std::move(library)),
      state_dim_(state_dim),
      action_dim_(action_dim),
      fit_(std::move(fit)),
      features_(library_.names()),
      equations_(std::move(equations)),
      xi_t_(fit_.coefficients.transpose()) {}

void SparseModel::Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double /*t*/,
                             Eigen::MatrixXd* xdot, ModelScratch* scratch) const {
  if (scratch->buffers.empty()) scratch->buffers.resize(1);
  Eigen::MatrixXd& theta = scratch->buffers[0];
  library_.Evaluate(x, u, &theta);
  xdot->noalias() = theta * xi_t_;
}

}  // namespace sindyrl
