// act "guided"'s terminal cost: the trained policy's value network, in the cost's units.

#include <cmath>

#include "policy/policy_snapshot.hpp"

namespace sindyrl {
namespace {

class ValueTerminal final : public TerminalCost {
 public:
  explicit ValueTerminal(PolicyPtr policy) : policy_(std::move(policy)) {}

  // The reward is −ℓ, so the cost-to-go beyond the horizon is −V (×scale: PPO learned V of
  // the scaled rewards). The value reads the policy's observation filter, as in training.
  void Evaluate(const Eigen::MatrixXd& x, Eigen::VectorXd* cost) const override {
    const Policy& p = policy_->policy;
    const Eigen::MatrixXd z = (x.rowwise() - p.obs_mean()).array().rowwise() / p.obs_std().array();
    MlpWorkspace ws;
    *cost = -policy_->value_scale * policy_->value->Forward(z, &ws).col(0);
  }

  // ∂(−s·V(z))/∂x with z = (x − mean)/std: the network's exact input gradient through the filter.
  bool Gradient(const Eigen::VectorXd& x, Eigen::VectorXd* grad) const override {
    const Policy& p = policy_->policy;
    const Eigen::VectorXd z =
        ((x.transpose() - p.obs_mean()).array() / p.obs_std().array()).transpose();
    const Eigen::RowVectorXd dz = policy_->value->InputJacobian(z).row(0);
    *grad = (-policy_->value_scale * dz.array() / p.obs_std().array()).transpose();
    return true;
  }

 private:
  PolicyPtr policy_;  // keeps the network and the filter alive while a plan uses them
};

}  // namespace

TerminalCostPtr ValueTerminalCost(const PolicyPtr& policy) {
  if (!policy || !policy->value || !std::isfinite(policy->value_scale)) return nullptr;
  return std::make_shared<const ValueTerminal>(policy);
}

}  // namespace sindyrl
