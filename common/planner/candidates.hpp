#pragma once
// What the sampling planners (random shooting, CEM) share: the tape of candidate sequences,
// their rollouts through the uncertainty mode's copies, and the candidates' costs.

#include <Eigen/Dense>

#include "planner/planner.hpp"
#include "planner/rollout_internal.hpp"

namespace sindyrl {

// Index of the cheapest finite cost (the first on ties); -1 if none is finite.
Eigen::Index ArgMin(const Eigen::VectorXd& costs);

class Candidates {
 public:
  explicit Candidates(const PlannerOptions& o) : options_(o) {}

  ActionTape& tape() { return tape_; }
  const Eigen::VectorXd& costs() const { return costs_; }

  // Draws the tape as `draws` says and evaluates it through the uncertainty mode's copies,
  // each copy's cost with terminal(x_H) added where there is one.
  void Evaluate(const DynamicsModel& model, const ControlProblem& problem,
                const Eigen::VectorXd& x0, double t0, const TapeDraws& draws,
                const TerminalCost* terminal);

 private:
  const PlannerOptions& options_;
  ActionTape tape_;
  Eigen::MatrixXd copy_costs_;
  Eigen::VectorXd costs_;
  RolloutWorkspace ws_;
  Eigen::MatrixXd terminal_states_;
  Eigen::VectorXd terminal_costs_;
};

}  // namespace sindyrl
