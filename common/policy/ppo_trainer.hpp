#pragma once
// Clipped PPO with GAE in the model (Schulman et al. 2017; sindy-rl trains its policies so, in
// RLlib). Each iteration rolls ⌈batch / rollout_length⌉ parallel rows of rollout_length steps
// from start states drawn with the rng, acting with the Gaussian policy's samples (the model
// gets them clipped to the bounds), reward −ℓ. A row whose state (or cost) turns non-finite ends
// its episode there with no bootstrap and restarts from a fresh start; at the rollout's end the
// return is bootstrapped from the value network. Then `epochs` passes of shuffled minibatches:
//   loss = −min(ρA, clip(ρ, 1 ± clip)A) + value_coef·½max((V − R)², (V_clip − R)²) − c_e·H,
// ρ = π(a|x)/π_old(a|x), A the GAE advantage normalized per minibatch, R = A + V_old,
// V_clip = V_old + clip(V − V_old, ±value_clip) (PPO2's value clip), H the Gaussian's entropy;
// the gradient's global norm over the policy, its log-std and the value network is capped at
// grad_clip, then Adam steps all three. The value network sees the policy's observation filter.

#include <vector>

#include "nn/mlp.hpp"
#include "policy/policy.hpp"

namespace sindyrl {

// GAE(γ, λ) of one row's trajectory: values(k) = V(x_k); terminal[k] means the episode ended
// after step k (nothing bootstrapped past it); bootstrap = V(x_T) after the last step when it
// is not terminal. Returns the advantages (the value targets are advantages + values).
Eigen::VectorXd Gae(const Eigen::VectorXd& rewards, const Eigen::VectorXd& values,
                    const std::vector<char>& terminal, double bootstrap, double gamma,
                    double lambda);

// log π(a|x) per row of the policy's Gaussian in action units (the bounds' h included).
Eigen::VectorXd GaussianLogProb(const Policy& policy, const Eigen::MatrixXd& x,
                                const Eigen::MatrixXd& a, PolicyWorkspace* ws);

// A minibatch: states, the sampled (unclipped) actions, and what the collection computed.
struct PpoSamples {
  Eigen::MatrixXd x, a;
  Eigen::VectorXd logp_old, value_old, advantage, value_target;
};

struct PpoGradients {
  MlpParameters policy, value;
  Eigen::RowVectorXd log_std;
};

struct PpoWorkspace {
  PolicyWorkspace policy;
  MlpWorkspace value;
  Eigen::MatrixXd z;
};

// The minibatch's mean loss (advantages used as given) and its exact gradient into *grads.
double PpoLoss(const Policy& policy, const Mlp& value_net, const PpoOptions& options,
               const PpoSamples& s, PpoGradients* grads, PpoWorkspace* ws);

// Running mean and variance of rows (Chan et al.'s merge of batch moments), for the
// observation filter and the return's scale. A batch whose moments overflow is skipped.
struct RunningMoments {
  double count = 0;
  Eigen::RowVectorXd mean, var;
  void Update(const Eigen::MatrixXd& rows);
};

class PpoTrainer final : public PolicyTrainer {
 public:
  PpoTrainer(const PolicyTrainerOptions& options, int state_dim, const Eigen::VectorXd& u_low,
             const Eigen::VectorXd& u_high);

  const char* kind() const override { return "ppo"; }
  // ⌈steps / (rows·rollout_length)⌉ iterations, at least 1. surrogate_return: the last batch's
  // mean undiscounted return per row (Σ −ℓ over its rollout_length steps, unscaled).
  TrainResult Train(const DynamicsModel& model, const ControlProblem& problem,
                    const Eigen::MatrixXd& start_states, int64_t steps, Rng* rng) override;
  const Policy& policy() const override { return policy_; }
  const Mlp& value_net() const { return value_; }
  const Mlp* value() const override { return &value_; }
  // The return's std the rewards were last divided by (1 without reward scaling).
  double value_scale() const override;
  void Load(const Policy& policy, const Mlp* value) override;

 private:
  // The rollouts into batch_; returns the mean return per row and counts diverged episodes.
  double Collect(const DynamicsModel& model, const ControlProblem& problem,
                 const Eigen::MatrixXd& starts, Rng* rng, int64_t* diverged);
  // Filter update, old log-probs and values, reward scale, GAE: fills samples_.
  void Prepare();
  void Optimize(Rng* rng);
  void Step(PpoGradients* grads);

  PpoOptions options_;
  int length_, rows_;
  Integrator integrator_;
  Policy policy_;
  Mlp value_;
  Adam policy_adam_, value_adam_;
  Eigen::RowVectorXd log_std_m_, log_std_v_;
  int64_t log_std_steps_ = 0;
  RunningMoments obs_stats_, return_stats_;
  // Step k of row r at index k·rows + r; x_last the states after the last step.
  Eigen::MatrixXd x_, a_, x_last_;
  Eigen::VectorXd reward_;
  std::vector<char> terminal_;
  std::vector<char> diverging_;  // the sample's episode ended in a non-finite state
  PpoSamples samples_, minibatch_;
  PpoWorkspace ws_;
  StepScratch scratch_;
  PpoGradients grads_;
};

}  // namespace sindyrl
