#pragma once
// The policy's gradient through the model (PILCO's and SVG's analytic policy gradient, with a
// deterministic policy): a batch of rollouts of `horizon` steps from sampled start states under
// the clipped mean action, the objective the batch's mean of Σ_k γ^k ℓ(x_k, u_k, k·dt), and its
// gradient by backpropagation through time with the step's exact (A_d, B_d) (LinearizeStep:
// the integrator's stages and the angle projection, from the model's own Jacobian):
//   λ_H = 0,  g_u = γ^k ∂ℓ/∂u + B_dᵀ λ_{k+1} (0 where the clip is active),
//   λ_k = γ^k ∂ℓ/∂x + A_dᵀ λ_{k+1} + (∂μ/∂x)ᵀ g_u,  ∂J/∂θ += (∂μ/∂θ)ᵀ g_u.
// Adam then steps θ. A rollout whose state, cost or derivatives turn non-finite contributes
// nothing to its batch (counted as diverged). The log-std is not trained.
//
// The horizon is short on purpose: over long horizons a chaotic system's gradient explodes
// (the PyTorch reference: 50 steps trained the pendulum, 100 did not).

#include "nn/mlp.hpp"
#include "policy/policy.hpp"

namespace sindyrl {

class GradientTrainer final : public PolicyTrainer {
 public:
  GradientTrainer(const PolicyTrainerOptions& options, int state_dim, const Eigen::VectorXd& u_low,
                  const Eigen::VectorXd& u_high);

  const char* kind() const override { return "gradient"; }
  // Iterations of `batch` rollouts of `horizon` steps: ⌈steps / (batch·horizon)⌉, at least 1.
  // surrogate_return: the last batch's mean discounted return Σ_k γ^k (−ℓ) (finite rollouts).
  TrainResult Train(const DynamicsModel& model, const ControlProblem& problem,
                    const Eigen::MatrixXd& start_states, int64_t steps, Rng* rng) override;
  const Policy& policy() const override { return policy_; }
  Policy* mutable_policy() { return &policy_; }
  void Load(const Policy& policy, const Mlp* value) override;

  // One Adam step from the rows of x0 (the batch). Returns the batch's mean discounted return
  // over its finite rollouts (−∞ if none is); *diverged counts the others.
  double Update(const DynamicsModel& model, const ControlProblem& problem,
                const Eigen::MatrixXd& x0, int64_t* diverged);
  // The batch's mean discounted return from x0 and, into *grads, the gradient of the mean
  // discounted cost (its negative) with respect to the network's parameters; no step taken.
  double Gradient(const DynamicsModel& model, const ControlProblem& problem,
                  const Eigen::MatrixXd& x0, MlpParameters* grads, int64_t* diverged);

 private:
  // The forward pass of Update: states, actions and the per-row linearizations of each step.
  double Forward(const DynamicsModel& model, const ControlProblem& problem,
                 const Eigen::MatrixXd& x0);
  // The backward pass over what Forward stored: the parameters' gradient into grads_.
  void Backward();

  GradientOptions options_;
  Integrator integrator_;
  Policy policy_;
  Adam adam_;
  // Per step k: states (B × nx), unclipped means (B × nu), the cost's γ^k-weighted gradients,
  // and per row the step's A_d, B_d (index k·B + r).
  std::vector<Eigen::MatrixXd> x_, mean_, lx_, lu_;
  std::vector<Eigen::MatrixXd> a_, b_;
  std::vector<char> alive_;
  PolicyWorkspace ws_;
  MlpParameters grads_, step_grads_;
};

}  // namespace sindyrl
