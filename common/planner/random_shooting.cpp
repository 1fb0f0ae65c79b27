#include "planner/random_shooting.hpp"

#include <limits>

#include "planner/candidates.hpp"

namespace sindyrl {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

class RandomShooting final : public Planner {
 public:
  explicit RandomShooting(const PlannerOptions& o) : options_(o), candidates_(options_) {}

  PlanResult Plan(const DynamicsModel& model, const ControlProblem& problem,
                  const Eigen::VectorXd& x0, double t0) override {
    const uint32_t plan = plans_++;
    ActionTape& tape = candidates_.tape();
    tape.Resize(options_.population, options_.horizon, static_cast<int>(problem.u_low.size()));
    TapeDraws draws;
    draws.stream = {options_.seed, plan, 0, DrawPurpose::kUniformAction};
    candidates_.Evaluate(model, problem, x0, t0, draws, terminal_.get());
    const Eigen::Index best = ArgMin(candidates_.costs());
    PlanResult r;
    r.plan = tape.Sequence(best < 0 ? 0 : best);
    r.action = r.plan.row(0).transpose();
    r.expected_cost = best < 0 ? kInf : candidates_.costs()(best);
    if (guide_.rows() == options_.horizon && guide_.cols() == tape.nu()) {
      // The guide is one more candidate, scored by the same rollouts (aggregate model).
      Eigen::VectorXd cost;
      std::vector<Eigen::MatrixXd> steps(static_cast<size_t>(options_.horizon));
      for (int k = 0; k < options_.horizon; ++k) steps[static_cast<size_t>(k)] = guide_.row(k);
      EvaluateSequences(model, problem, x0, t0, steps, &cost, &guide_ws_, options_.integrator,
                        terminal_ ? &terminal_states_ : nullptr);
      if (terminal_) AddTerminalCosts(*terminal_, terminal_states_, cost, &terminal_costs_);
      if (cost(0) < r.expected_cost) {
        r.plan = guide_;
        r.action = r.plan.row(0).transpose();
        r.expected_cost = cost(0);
      }
    }
    guide_.resize(0, 0);
    terminal_.reset();
    return r;
  }
  void Reset() override {}
  void Guide(const Eigen::MatrixXd& actions, TerminalCostPtr terminal) override {
    guide_ = actions;
    terminal_ = std::move(terminal);
  }

 private:
  PlannerOptions options_;
  Candidates candidates_;
  uint32_t plans_ = 0;
  Eigen::MatrixXd guide_;
  TerminalCostPtr terminal_;  // the next plan's (Guide), then cleared
  RolloutWorkspace guide_ws_;
  Eigen::MatrixXd terminal_states_;
  Eigen::VectorXd terminal_costs_;
};

}  // namespace

std::unique_ptr<Planner> MakeRandomShootingPlanner(const PlannerOptions& options) {
  return std::make_unique<RandomShooting>(options);
}

}  // namespace sindyrl
