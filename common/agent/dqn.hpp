#pragma once
// agent.kind "dqn": the study's model-free baseline. A Q-network (ReLU hidden layers, linear
// output) maps an observation to one value per discrete action, the actions spaced uniformly
// over the (1-D) action bounds. ε-greedy acting; every observed transition is stored in a
// replay ring and followed by one minibatch gradient step against a periodically synced
// target network. The reward of a transition is −ℓ(x_next, u, t + dt) from the session's
// cost. Choices the study leaves open are documented in docs/baselines.md.
//
// Stateful and not thread-safe: the session serialises Observe and Act.

#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.hpp"
#include "core/random.hpp"
#include "cost/cost.hpp"
#include "nn/mlp.hpp"
#include "planner/planner.hpp"
#include "replay/replay_buffer.hpp"

namespace sindyrl {

enum class DqnObservation {
  kState,           // the state
  kStateReference,  // the state, then r(t) and dr/dt of each sine reference term of the cost
};
const char* DqnObservationName(DqnObservation o);  // "state", "state+reference"
std::optional<DqnObservation> ParseDqnObservation(std::string_view name);

enum class DqnLoss { kHuber, kSquared };
const char* DqnLossName(DqnLoss l);  // "huber", "squared"
std::optional<DqnLoss> ParseDqnLoss(std::string_view name);

struct DqnOptions {
  std::vector<int> hidden = {64, 64};
  int actions = 11;  // discrete actions, low to high inclusive
  double epsilon_start = 1.0;
  double epsilon_decay = 0.995;  // ε ← max(ε_min, ε·decay) after each observed transition
  double epsilon_min = 0.05;
  int64_t buffer_capacity = 2000;
  double gamma = 0.95;
  double lr = 1e-3;                // Adam
  int batch_size = 32;             // training starts once the buffer holds this many
  int target_sync = 100;           // gradient steps between copies into the target network
  DqnLoss loss = DqnLoss::kHuber;  // Huber with δ = 1
  DqnObservation observation = DqnObservation::kState;
  WeightInit init = WeightInit::kHeUniform;
  uint64_t seed = 1;

  Issue Validate() const;  // the first field that is wrong ("gamma"), or nothing
};

// The sine references a "state+reference" observation appends (r(t), dr/dt each), in cost
// order; none for "state".
std::vector<SineReference> DqnReferences(const Cost& cost, DqnObservation observation);
// The observation's size: the state, then two values per reference.
int DqnObservationSize(int state_dim, const Cost& cost, DqnObservation observation);
// The Q-network's layer sizes: observation, hidden..., one output per action.
std::vector<int> DqnLayerSizes(int observation_size, const DqnOptions& options);

struct DqnAction {
  Eigen::VectorXd u;     // one value, on the action grid
  int index = 0;         // into the grid
  std::string source;    // "exploration" | "policy"
  double epsilon = 0.0;  // ε used for this choice (0 when greedy)
};

struct DqnStats {
  int64_t transitions = 0;  // observed in total
  int64_t buffer_size = 0;
  int64_t gradient_steps = 0;
  int64_t target_syncs = 0;
  double epsilon = 1.0;
  std::optional<double> loss;  // moving average (weight 0.01) of the minibatch TD loss
};

class DqnAgent {
 public:
  // problem: the session's dt, bounds and cost (its angles are not used). Throws
  // Error(kInvalidArgument) for invalid options, an action that is not 1-D, or a
  // "state+reference" observation without a reference term in the cost.
  DqnAgent(int state_dim, const ControlProblem& problem, const DqnOptions& options);

  // Stores (obs(x, t), a, r, obs(x_next, t + dt)), a the grid action nearest to u, decays ε,
  // and takes one gradient step once the buffer holds a minibatch. Error(kInvalidArgument)
  // naming "transition.x" etc. for a wrong size or a non-finite value or cost.
  void Observe(const Transition& transition);
  // The whole batch is checked first (messages name "transitions[i].x" etc.), so a bad one
  // changes nothing; then each is observed in order.
  void Observe(std::span<const Transition> batch);
  // ε-greedy (greedy: the policy's action, ε not used and no random draw).
  DqnAction Act(const Eigen::VectorXd& x, double t, bool greedy);

  Eigen::VectorXd Observation(const Eigen::VectorXd& x, double t) const;
  Eigen::VectorXd QValues(const Eigen::VectorXd& x, double t);
  // Reward of a transition: −ℓ(x_next, u, t + dt).
  double Reward(const Transition& transition) const;

  int observation_dim() const { return obs_dim_; }
  const Eigen::VectorXd& action_grid() const { return grid_; }
  const Mlp& network() const { return online_; }
  const DqnOptions& options() const { return options_; }
  double epsilon() const { return epsilon_; }
  DqnStats stats() const;

 private:
  void CheckState(const Eigen::VectorXd& x, const std::string& field) const;
  void Check(const Transition& transition, const std::string& field) const;
  void Store(const Transition& transition);
  void Push(const Eigen::VectorXd& obs, int action, double reward, const Eigen::VectorXd& next);
  void TrainStep();

  DqnOptions options_;
  int nx_;
  double dt_;
  Cost cost_;
  std::vector<SineReference> references_;  // appended to the observation, cost order
  int obs_dim_;
  Eigen::VectorXd grid_;

  Rng explore_rng_, sample_rng_;
  Mlp online_, target_;
  Adam adam_;
  double epsilon_;

  // Replay ring, grown up to options_.buffer_capacity rows.
  Eigen::MatrixXd obs_, next_obs_;
  std::vector<int> action_;
  Eigen::VectorXd reward_;
  int64_t size_ = 0, head_ = 0, transitions_ = 0;

  int64_t target_syncs_ = 0;
  std::optional<double> loss_;

  MlpWorkspace ws_, target_ws_;
  MlpParameters grads_;
  Eigen::MatrixXd batch_obs_, batch_next_, dq_;
  std::vector<Eigen::Index> batch_rows_;
};

}  // namespace sindyrl
