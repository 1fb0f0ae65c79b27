#pragma once
// Policies learned in a model (Dyna): a network π(x) trained on rollouts of a DynamicsModel
// instead of the real system, then served in one forward pass. Everything here is the core's:
// no JSON, no sessions; a session (later) owns a PolicyTrainer and republishes its policy.
//
// The policy is a Gaussian with a state-independent log-std: mean μ(x) = c + h ⊙ y(z), y the
// MLP's output, z = (x − obs_mean) / obs_std the observation as the trainer normalizes it
// (identity unless it does), c and h the centre and half-range of the action bounds (1 where a
// bound is not finite), so the network works in units of the bounds whatever their size. Acting
// serves the mean, clipped to the bounds; the std is for a trainer that explores (PPO).

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/random.hpp"
#include "model/dynamics_model.hpp"
#include "nn/mlp.hpp"
#include "planner/planner.hpp"

namespace sindyrl {

struct PolicyOptions {
  std::vector<int> hidden = {64, 64};  // sindy-rl's (RLlib's default fcnet_hiddens)
  Activation activation = Activation::kTanh;
  double initial_log_std = 0.0;  // RLlib's free log-std starts at 0 (σ = 1 in network units)
  // The output layer's initial weights are scaled by this, so the first mean is ≈ the bounds'
  // centre for every state (as PPO implementations initialize the policy head, std 0.01).
  double output_scale = 0.01;

  Issue Validate() const;  // "hidden[1]", "initial_log_std", "output_scale"
};

// The buffers of a batched forward (and backward) pass; grow to the largest batch, then reused.
struct PolicyWorkspace {
  MlpWorkspace net;
  Eigen::MatrixXd z, mean, dz;
};

// The buffers of a single-state act (Policy::ActInto): one row per layer, sized on first use to
// the policy's shapes; a warm call for the same shapes does not allocate.
struct PolicyScratch {
  Eigen::MatrixXd z;
  std::vector<Eigen::MatrixXd> a;
};

class Policy {
 public:
  Policy() = default;
  // Weights drawn from rng (Xavier-uniform, the output layer scaled by output_scale).
  Policy(int state_dim, const Eigen::VectorXd& u_low, const Eigen::VectorXd& u_high,
         const PolicyOptions& options, Rng* rng);
  // A stored policy rebuilt from its parts (centre and half-range follow from the bounds as
  // above, so it acts bit for bit as the one stored). Error(kInternal) when they do not fit.
  Policy(Mlp net, const Eigen::VectorXd& u_low, const Eigen::VectorXd& u_high,
         Eigen::RowVectorXd log_std, const Eigen::RowVectorXd& obs_mean,
         const Eigen::RowVectorXd& obs_std);

  int state_dim() const { return net_.input_dim(); }
  int action_dim() const { return net_.output_dim(); }
  const Eigen::VectorXd& u_low() const { return u_low_; }
  const Eigen::VectorXd& u_high() const { return u_high_; }

  // Row i of *u: the mean action at row i of x, clipped to the bounds (what act serves).
  void Act(const Eigen::MatrixXd& x, Eigen::MatrixXd* u, PolicyWorkspace* ws) const;
  // The same for one state: x holds state_dim() values, u receives action_dim(). The bits of
  // the batched Act on a one-row batch, without its allocations (what act serves).
  void ActInto(const double* x, double* u, PolicyScratch* scratch) const;
  // ActInto on a scratch of the calling thread's; allocates the returned vector only.
  Eigen::VectorXd Act(const Eigen::VectorXd& x) const;

  // The unclipped mean μ(x) for the n rows of x, a view into ws->mean (kept for MeanBackward).
  Eigen::Block<Eigen::MatrixXd> Mean(const Eigen::MatrixXd& x, PolicyWorkspace* ws) const;
  // Gradients of a loss with dLoss/dμ = dmean at the last Mean(x, ws): the network's into
  // *grads (overwritten), dLoss/dx into *dx if given.
  void MeanBackward(const Eigen::MatrixXd& dmean, PolicyWorkspace* ws, MlpParameters* grads,
                    Eigen::MatrixXd* dx = nullptr) const;

  // The std of each action in action units: h ⊙ exp(log_std).
  Eigen::RowVectorXd ActionStd() const;

  const Mlp& net() const { return net_; }
  Mlp* mutable_net() { return &net_; }
  // Log-std in network units (the action's std is h·exp(log_std)).
  const Eigen::RowVectorXd& log_std() const { return log_std_; }
  Eigen::RowVectorXd* mutable_log_std() { return &log_std_; }
  const Eigen::RowVectorXd& obs_mean() const { return obs_mean_; }
  const Eigen::RowVectorXd& obs_std() const { return obs_std_; }
  void SetObservationFilter(const Eigen::RowVectorXd& mean, const Eigen::RowVectorXd& std);
  const Eigen::RowVectorXd& centre() const { return centre_; }
  const Eigen::RowVectorXd& half_range() const { return half_; }

 private:
  Mlp net_;
  Eigen::VectorXd u_low_, u_high_;
  Eigen::RowVectorXd centre_, half_, log_std_, obs_mean_, obs_std_;

  void SetBounds(const Eigen::VectorXd& u_low, const Eigen::VectorXd& u_high);
};

// Clamps every row of *u to [low, high].
void ClipActions(const Eigen::VectorXd& low, const Eigen::VectorXd& high, Eigen::MatrixXd* u);

// One step of the batch x (n × nx) under actions u at time t, as the planner's rollouts take it
// (the map of a discrete model, one Euler or RK4 step of a continuous one, angle pairs put
// back on the unit circle). *x_next resized n × nx.
struct StepScratch {
  ModelScratch model;
  Eigen::MatrixXd k1, k2, k3, k4, stage;
};
void StepBatch(const DynamicsModel& model, const ControlProblem& problem, Integrator integrator,
               const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
               Eigen::MatrixXd* x_next, StepScratch* scratch);

// The mean undiscounted return Σ_{k<length} −ℓ(x_k, u_k, k·dt) of the policy's clipped mean
// action in the model from each row of starts; a row whose state turns non-finite stops there
// and counts −∞ (so is the mean). What "surrogate return" means in a TrainResult.
double EvaluatePolicy(const Policy& policy, const DynamicsModel& model,
                      const ControlProblem& problem, Integrator integrator,
                      const Eigen::MatrixXd& starts, int length);
// The same for any actor: act(x, &u) fills the n × nu actions of the n rows of x.
using BatchActor = std::function<void(const Eigen::MatrixXd& x, Eigen::MatrixXd* u)>;
double EvaluateActor(const BatchActor& act, const DynamicsModel& model,
                     const ControlProblem& problem, Integrator integrator,
                     const Eigen::MatrixXd& starts, int length);

// ---- trainers --------------------------------------------------------------------------------

// What a call to Train did (a value type, as FitResult is).
struct TrainResult {
  int64_t iterations = 0;       // optimizer updates (gradient) or PPO iterations
  int64_t surrogate_steps = 0;  // model steps taken (a batched step of n rows counts n)
  double surrogate_return = 0;  // the trainer's own measure of its last iteration (see each)
  double seconds = 0;
  int64_t diverged = 0;         // rollouts cut short because the model's state was not finite
  std::vector<double> history;  // surrogate_return per iteration
};

// Trains a policy in a model, warm: each Train continues from the policy, optimizer state and
// (PPO) value network and normalizers the previous left, so a session can train after every
// model it publishes.
class PolicyTrainer {
 public:
  virtual ~PolicyTrainer() = default;
  virtual const char* kind() const = 0;
  // About `steps` surrogate steps (whole iterations: at least one) in `model`, rollouts
  // starting from rows of start_states (drawn with rng), reward −ℓ of problem.cost.
  virtual TrainResult Train(const DynamicsModel& model, const ControlProblem& problem,
                            const Eigen::MatrixXd& start_states, int64_t steps, Rng* rng) = 0;
  virtual const Policy& policy() const = 0;
  // The value network of a trainer that has one (ppo), else null, and the factor that turns
  // its output into the reward's units (PPO's reward scale).
  virtual const Mlp* value() const { return nullptr; }
  virtual double value_scale() const { return 1.0; }
  // Continues from a stored policy (and value network, where the trainer has one and it is
  // given): what a restarted session trains on from. The optimizer's moments start afresh.
  virtual void Load(const Policy& policy, const Mlp* value) = 0;
};

// The gradient trainer: backpropagation through time in the model (gradient_trainer.hpp).
struct GradientOptions {
  int horizon = 50;  // the PyTorch reference trained at 50; 100 did not (chaotic gradients)
  int batch = 64;
  double learning_rate = 1e-3;
  double gamma = 0.99;
  double grad_clip = 0.0;  // the global gradient norm's cap; 0: none

  Issue Validate() const;
};

// Clipped PPO with GAE (ppo_trainer.hpp); the defaults are sindy-rl's.
struct PpoOptions {
  double learning_rate = 3e-4;
  double gamma = 0.99;
  double lambda = 0.95;
  double clip = 0.2;
  int batch = 4000;  // surrogate steps per iteration
  int minibatch = 128;
  int epochs = 30;
  double value_clip = 0.2;
  double grad_clip = 0.5;
  double value_coef = 0.5;
  double entropy_coef = 0.0;
  std::vector<int> value_hidden = {64, 64};
  bool normalize_observations = true;  // running mean/std of the states seen in rollouts
  bool scale_rewards = true;           // rewards divided by the running std of the return

  Issue Validate() const;
};

struct PolicyTrainerOptions {
  enum class Kind { kGradient, kPpo };
  Kind kind = Kind::kPpo;
  PolicyOptions policy;
  int rollout_length = 200;  // PPO's episodes in the model (steps before a reset)
  Integrator integrator = Integrator::kEuler;
  uint64_t seed = 0;  // the networks' initial weights
  GradientOptions gradient;
  PpoOptions ppo;

  Issue Validate() const;  // the policy's, "rollout_length", "gradient.horizon", "ppo.clip", ...
};
const char* PolicyTrainerKindName(PolicyTrainerOptions::Kind kind);  // "gradient", "ppo"

// The trainer `options` name for a system of state_dim states and these action bounds.
// Error(kInvalidArgument) with the options' issue when they are not valid.
std::unique_ptr<PolicyTrainer> MakePolicyTrainer(const PolicyTrainerOptions& options, int state_dim,
                                                 const Eigen::VectorXd& u_low,
                                                 const Eigen::VectorXd& u_high);

}  // namespace sindyrl
