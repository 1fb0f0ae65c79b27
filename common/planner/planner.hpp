#pragma once
// Receding-horizon planners over a DynamicsModel. A planner is stateful (its random stream and,
// for CEM, the warm-start plan) and belongs to one session; the model it plans with is
// immutable and may be shared.
//
// Rollouts are explicit Euler steps x_{k+1} = x_k + dt·f(x_k, u_k, t_k), batched over the
// whole population, with every angle pair (cos, sin) put back on the unit circle after each
// step. The cost of a sequence is Σ_{k=0}^{H−1} ℓ(x_k, u_k, t0 + k·dt). A rollout whose state
// or cost turns non-finite gets cost +∞, so it can never be chosen over a finite one.

#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/random.hpp"
#include "cost/cost.hpp"
#include "model/dynamics_model.hpp"

namespace sindyrl {

struct AnglePair {
  int cos_index = 0;
  int sin_index = 1;
};

struct ControlProblem {
  double dt = 0.05;
  Eigen::VectorXd u_low, u_high;
  std::vector<AnglePair> angles;
  Cost cost;
};

struct PlannerOptions {
  enum class Kind { kRandomShooting, kCem };
  Kind kind = Kind::kRandomShooting;
  int horizon = 30;
  int population = 500;
  uint64_t seed = 1;
  // CEM only.
  int iterations = 5;
  int elites = 0;         // 0: max(2, population / 10)
  double alpha = 0.1;     // smoothing: new = alpha·old + (1 − alpha)·elite statistic
  double init_std = 0.5;  // initial std as a fraction of (high − low)
  double min_std = 0.0;   // floor on the std (same units as the action)

  Issue Validate() const;  // the first field that is wrong ("horizon"), or nothing
};

const char* PlannerKindName(PlannerOptions::Kind kind);

struct PlanResult {
  Eigen::VectorXd action;      // first action of the chosen sequence (within bounds)
  double expected_cost = 0.0;  // its predicted cost (+∞ if every rollout diverged)
  Eigen::MatrixXd plan;        // horizon × nu, the chosen sequence
};

struct RolloutSplit;  // rollout.cpp: the second thread's half

// Per-planner scratch for batched rollouts.
struct RolloutWorkspace {
  Eigen::MatrixXd x, xdot;
  ModelScratch model;
  std::shared_ptr<RolloutSplit> split;  // created on the first two-thread evaluation
  double last_seconds = 0.0;            // the latest one-thread evaluation's wall time
};

// Large populations are evaluated in two halves on two threads, with results bit-identical to
// one thread (rows are independent and every step is computed row by row the same way).
// threads 0 (the default): two when the machine has two cores and a one-thread evaluation on
// the workspace took at least 1 ms (~30 thread starts), so small plans never pay for it, and
// back to one for a while when two were not faster (the other core busy); 1: always one;
// 2: two whenever the population has at least 128 rows (for tests).
void SetRolloutThreads(int threads);
int RolloutThreads();

// Puts each (cos, sin) pair of every row back on the unit circle.
void ProjectAngles(const std::vector<AnglePair>& angles, Eigen::MatrixXd* x);

// actions[k] is the population's action at step k (n × nu). costs resized to n.
void EvaluateSequences(const DynamicsModel& model, const ControlProblem& problem,
                       const Eigen::VectorXd& x0, double t0,
                       const std::vector<Eigen::MatrixXd>& actions, Eigen::VectorXd* costs,
                       RolloutWorkspace* workspace);

// One sequence u (H × nu) from x0: returns the H + 1 states (first row x0), same rollout as
// the planner's.
Eigen::MatrixXd Rollout(const DynamicsModel& model, const ControlProblem& problem,
                        const Eigen::VectorXd& x0, double t0, const Eigen::MatrixXd& u);

class Planner {
 public:
  virtual ~Planner() = default;
  virtual PlanResult Plan(const DynamicsModel& model, const ControlProblem& problem,
                          const Eigen::VectorXd& x0, double t0) = 0;
  // Forgets any warm start (e.g. after the model changed a lot); keeps the random stream.
  virtual void Reset() = 0;
};

std::unique_ptr<Planner> MakePlanner(const PlannerOptions& options);

}  // namespace sindyrl
