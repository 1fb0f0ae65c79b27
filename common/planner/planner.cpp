#include "planner/planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/error.hpp"
#include "planner/rollout_internal.hpp"

namespace sindyrl {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Index of the cheapest finite cost (the first on ties); -1 if none is finite.
Eigen::Index ArgMin(const Eigen::VectorXd& costs) {
  Eigen::Index best = -1;
  double best_cost = kInf;
  for (Eigen::Index i = 0; i < costs.size(); ++i) {
    if (costs(i) < best_cost) {
      best_cost = costs(i);
      best = i;
    }
  }
  return best;
}

// What both planners share: the tape, the rollouts of the uncertainty mode, the candidate costs.
class Candidates {
 public:
  explicit Candidates(const PlannerOptions& o) : options_(o) {}

  ActionTape& tape() { return tape_; }
  const Eigen::VectorXd& costs() const { return costs_; }

  void Evaluate(const DynamicsModel& model, const ControlProblem& problem,
                const Eigen::VectorXd& x0, double t0, uint32_t plan, uint32_t iteration) {
    const DrawStream draws{options_.seed, plan, iteration, DrawPurpose::kMember};
    const UncertaintyBatch batch = MakeUncertaintyBatch(options_.uncertainty, model.ensemble_size(),
                                                        options_.particles, draws);
    RolloutOptions ro;
    ro.integrator = options_.integrator;
    EvaluateBatch(model, problem, x0, t0, ViewOf(tape_), batch.batch, ro, &copy_costs_, &ws_);
    if (batch.batch.members.size() == 1) {
      costs_ = copy_costs_.col(0);
    } else {
      AggregateCosts(copy_costs_, batch, options_.kappa, options_.divergence, &costs_);
    }
  }

 private:
  const PlannerOptions& options_;
  ActionTape tape_;
  Eigen::MatrixXd copy_costs_;
  Eigen::VectorXd costs_;
  RolloutWorkspace ws_;
};

// The report's planner: i.i.d. uniform sequences within bounds, first action of the cheapest.
class RandomShooting final : public Planner {
 public:
  explicit RandomShooting(const PlannerOptions& o) : options_(o), candidates_(options_) {}

  PlanResult Plan(const DynamicsModel& model, const ControlProblem& problem,
                  const Eigen::VectorXd& x0, double t0) override {
    const uint32_t plan = plans_++;
    ActionTape& tape = candidates_.tape();
    tape.Resize(options_.population, options_.horizon, static_cast<int>(problem.u_low.size()));
    DrawUniform({options_.seed, plan, 0, DrawPurpose::kUniformAction}, problem, &tape,
                nn::ActiveKernelIsa());
    candidates_.Evaluate(model, problem, x0, t0, plan, 0);
    const Eigen::Index best = ArgMin(candidates_.costs());
    PlanResult r;
    r.plan = tape.Sequence(best < 0 ? 0 : best);
    r.action = r.plan.row(0).transpose();
    r.expected_cost = best < 0 ? kInf : candidates_.costs()(best);
    return r;
  }
  void Reset() override {}

 private:
  PlannerOptions options_;
  Candidates candidates_;
  uint32_t plans_ = 0;
};

// Cross-entropy method: Gaussian sequences around a mean warm-started from the previous plan
// (shifted one step), refit to the elites each iteration. Sample 0 is the mean itself, so a
// good warm start is never lost to sampling noise.
class Cem final : public Planner {
 public:
  explicit Cem(const PlannerOptions& o) : options_(o), candidates_(options_) {}

  PlanResult Plan(const DynamicsModel& model, const ControlProblem& problem,
                  const Eigen::VectorXd& x0, double t0) override {
    const uint32_t plan = plans_++;
    const int n = options_.population, h = options_.horizon;
    const int nu = static_cast<int>(problem.u_low.size());
    const Eigen::RowVectorXd lo = problem.u_low.transpose(), hi = problem.u_high.transpose();
    const int elites = options_.elites > 0 ? std::min(options_.elites, n) : std::max(2, n / 10);

    Eigen::MatrixXd mean(h, nu);
    if (warm_.rows() == h && warm_.cols() == nu) {
      mean.topRows(h - 1) = warm_.bottomRows(h - 1);
      mean.row(h - 1) = warm_.row(h - 1);
    } else {
      mean = (0.5 * (lo + hi)).replicate(h, 1);
    }
    Eigen::MatrixXd stddev = (options_.init_std * (hi - lo)).replicate(h, 1);

    ActionTape& tape = candidates_.tape();
    tape.Resize(n, h, nu);
    Eigen::MatrixXd best_plan = mean;
    double best_cost = kInf;
    for (int it = 0; it < options_.iterations; ++it) {
      DrawNormal({options_.seed, plan, static_cast<uint32_t>(it), DrawPurpose::kNormalAction}, mean,
                 stddev, problem, &tape, nn::ActiveKernelIsa());
      candidates_.Evaluate(model, problem, x0, t0, plan, static_cast<uint32_t>(it));
      const Eigen::Index best = SelectElites(candidates_.costs(), elites);
      if (candidates_.costs()(best) < best_cost) {
        best_cost = candidates_.costs()(best);
        best_plan = tape.Sequence(best);
      }
      UpdateDistribution(tape, elites, &mean, &stddev);
    }
    warm_ = best_plan;
    PlanResult r;
    r.plan = best_plan;
    r.action = best_plan.row(0).transpose();
    r.expected_cost = best_cost;
    return r;
  }

  void Reset() override { warm_.resize(0, 0); }

 private:
  // The `elites` cheapest rows, ties by index (a strict order, so the set is unique), into
  // elite_rows_ in increasing row order; returns the cheapest.
  Eigen::Index SelectElites(const Eigen::VectorXd& costs, int elites) {
    const Eigen::Index n = costs.size();
    keyed_.resize(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) keyed_[static_cast<size_t>(i)] = {costs(i), i};
    std::nth_element(keyed_.begin(), keyed_.begin() + (elites - 1), keyed_.end());
    const auto best = std::min_element(keyed_.begin(), keyed_.begin() + elites);
    elite_rows_.resize(static_cast<size_t>(elites));
    for (int e = 0; e < elites; ++e)
      elite_rows_[static_cast<size_t>(e)] = keyed_[static_cast<size_t>(e)].second;
    std::sort(elite_rows_.begin(), elite_rows_.end());
    return best->second;
  }

  // mean, std ← alpha·old + (1 − alpha)·(the elites' mean, population std), std ≥ min_std.
  void UpdateDistribution(const ActionTape& tape, int elites, Eigen::MatrixXd* mean,
                          Eigen::MatrixXd* stddev) const {
    const double a = options_.alpha;
    for (int k = 0; k < tape.horizon(); ++k) {
      for (int j = 0; j < tape.nu(); ++j) {
        const double* row = tape.draw(k * tape.nu() + j);
        double m = 0.0;
        for (Eigen::Index e : elite_rows_) m += row[e];
        m /= elites;
        double s = 0.0;
        for (Eigen::Index e : elite_rows_) s += (row[e] - m) * (row[e] - m);
        s = std::sqrt(s / elites);
        (*mean)(k, j) = a * (*mean)(k, j) + (1.0 - a) * m;
        (*stddev)(k, j) = std::max(a * (*stddev)(k, j) + (1.0 - a) * s, options_.min_std);
      }
    }
  }

  PlannerOptions options_;
  Candidates candidates_;
  uint32_t plans_ = 0;
  Eigen::MatrixXd warm_;
  std::vector<std::pair<double, Eigen::Index>> keyed_;
  std::vector<Eigen::Index> elite_rows_;
};

}  // namespace

const char* PlannerKindName(PlannerOptions::Kind kind) {
  return kind == PlannerOptions::Kind::kCem ? "cem" : "random_shooting";
}

const char* IntegratorName(Integrator integrator) {
  return integrator == Integrator::kRk4 ? "rk4" : "euler";
}

const char* UncertaintyName(Uncertainty mode) {
  switch (mode) {
    case Uncertainty::kAggregate:
      return "aggregate";
    case Uncertainty::kTsInf:
      return "tsinf";
    case Uncertainty::kTs1:
      return "ts1";
    case Uncertainty::kMeanStd:
      return "mean_std";
  }
  return "aggregate";
}

Issue PlannerOptions::Validate() const {
  if (horizon < 1 || horizon > 1000) return FieldIssue{"horizon", IntegerRange(1, 1000)};
  if (population < 1 || population > 1000000) {
    return FieldIssue{"population", IntegerRange(1, 1000000)};
  }
  if (kind == Kind::kCem) {
    if (iterations < 1 || iterations > 100) return FieldIssue{"iterations", IntegerRange(1, 100)};
    if (elites < 0 || elites > population) {
      return FieldIssue{"elites", "must be an integer from 0 to population"};
    }
    if (!(alpha >= 0 && alpha < 1)) return FieldIssue{"alpha", "must be in [0, 1)"};
    if (!(init_std > 0 && std::isfinite(init_std))) {
      return FieldIssue{"init_std", "must be a finite number > 0"};
    }
    if (!(min_std >= 0 && std::isfinite(min_std))) {
      return FieldIssue{"min_std", "must be a finite number >= 0"};
    }
  }
  if (particles < 1 || particles > 1000) {
    return FieldIssue{"uncertainty.particles", IntegerRange(1, 1000)};
  }
  if (!(kappa >= 0 && std::isfinite(kappa))) {
    return FieldIssue{"uncertainty.kappa", "must be a finite number >= 0"};
  }
  return std::nullopt;
}

std::unique_ptr<Planner> MakePlanner(const PlannerOptions& options) {
  if (const Issue issue = options.Validate()) throw FieldError(*issue);
  switch (options.kind) {
    case PlannerOptions::Kind::kRandomShooting:
      return std::make_unique<RandomShooting>(options);
    case PlannerOptions::Kind::kCem:
      return std::make_unique<Cem>(options);
  }
  return nullptr;
}

}  // namespace sindyrl
