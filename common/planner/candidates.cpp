#include "planner/candidates.hpp"

#include <limits>

namespace sindyrl {

// Index of the cheapest finite cost (the first on ties); -1 if none is finite.
Eigen::Index ArgMin(const Eigen::VectorXd& costs) {
  Eigen::Index best = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < costs.size(); ++i) {
    if (costs(i) < best_cost) {
      best_cost = costs(i);
      best = i;
    }
  }
  return best;
}

void Candidates::Evaluate(const DynamicsModel& model, const ControlProblem& problem,
                          const Eigen::VectorXd& x0, double t0, const TapeDraws& draws,
                          const TerminalCost* terminal) {
  const DrawStream members{options_.seed, draws.stream.plan, draws.stream.iteration,
                           DrawPurpose::kMember};
  const UncertaintyBatch batch = MakeUncertaintyBatch(options_.uncertainty, model.ensemble_size(),
                                                      options_.particles, members);
  RolloutOptions ro;
  ro.integrator = options_.integrator;
  DrawAndEvaluate(model, problem, x0, t0, draws, &tape_, batch.batch, ro, &copy_costs_, &ws_,
                  terminal ? &terminal_states_ : nullptr);
  if (terminal) {
    // Copy s of candidate r is row s·rows + r of the states, element s·rows + r of the costs.
    AddTerminalCosts(*terminal, terminal_states_,
                     Eigen::Map<Eigen::VectorXd>(copy_costs_.data(), copy_costs_.size()),
                     &terminal_costs_);
  }
  if (batch.batch.members.size() == 1) {
    costs_ = copy_costs_.col(0);
  } else {
    AggregateCosts(copy_costs_, batch, options_.kappa, options_.divergence, &costs_);
  }
}

}  // namespace sindyrl
