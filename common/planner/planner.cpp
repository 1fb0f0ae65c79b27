#include "planner/planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "planner/ilqr.hpp"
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

  // Draws the tape as `draws` says and evaluates it through the uncertainty mode's copies,
  // each copy's cost with terminal(x_H) added where there is one.
  void Evaluate(const DynamicsModel& model, const ControlProblem& problem,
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

 private:
  const PlannerOptions& options_;
  ActionTape tape_;
  Eigen::MatrixXd copy_costs_;
  Eigen::VectorXd costs_;
  RolloutWorkspace ws_;
  Eigen::MatrixXd terminal_states_;
  Eigen::VectorXd terminal_costs_;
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
    if (guide_.rows() == h && guide_.cols() == nu) {
      mean = guide_;
    } else if (warm_.rows() == h && warm_.cols() == nu) {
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
      TapeDraws draws;
      draws.stream = {options_.seed, plan, static_cast<uint32_t>(it), DrawPurpose::kNormalAction};
      draws.mean = &mean;
      draws.stddev = &stddev;
      candidates_.Evaluate(model, problem, x0, t0, draws, terminal_.get());
      const Eigen::Index best = SelectElites(candidates_.costs(), elites);
      if (candidates_.costs()(best) < best_cost) {
        best_cost = candidates_.costs()(best);
        best_plan = tape.Sequence(best);
      }
      UpdateDistribution(tape, elites, &mean, &stddev);
    }
    warm_ = best_plan;
    guide_.resize(0, 0);
    terminal_.reset();
    PlanResult r;
    r.plan = best_plan;
    r.action = best_plan.row(0).transpose();
    r.expected_cost = best_cost;
    return r;
  }

  void Reset() override { warm_.resize(0, 0); }
  void Guide(const Eigen::MatrixXd& actions, TerminalCostPtr terminal) override {
    guide_ = actions;
    terminal_ = std::move(terminal);
  }

 private:
  // The `elites` cheapest rows, ties by index (a strict order, so the set is unique), into
  // elite_rows_ in increasing row order; returns the cheapest (the first on ties).
  Eigen::Index SelectElites(const Eigen::VectorXd& costs, int elites) {
    const double threshold = EliteThreshold(costs, elites);
    const Eigen::Index n = costs.size();
    int below = 0;
    for (Eigen::Index i = 0; i < n; ++i) below += costs(i) < threshold;
    elite_rows_.clear();
    int at = elites - below;  // rows at the threshold still to take, in row order
    Eigen::Index best = -1;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double c = costs(i);
      if (c < threshold || (c == threshold && at-- > 0)) {
        elite_rows_.push_back(i);
        if (best < 0 || c < costs(best)) best = i;
      }
    }
    return best;
  }

  // The elites-th smallest cost. nth_element over every row costs more than the rest of a CEM
  // iteration's bookkeeping, so a large population first keeps only the rows at or below a
  // generous estimate of it (a quantile of every 8th row) and selects among those; should the
  // estimate keep too few, it falls back to all rows. Either way the value is exact.
  double EliteThreshold(const Eigen::VectorXd& costs, int elites) {
    const Eigen::Index n = costs.size();
    constexpr Eigen::Index kStride = 8;
    if (n >= 64 * kStride && elites <= n / 4) {
      sorted_.clear();
      for (Eigen::Index i = 0; i < n; i += kStride) sorted_.push_back(costs(i));
      const auto m = static_cast<Eigen::Index>(sorted_.size());
      const Eigen::Index rank = std::min<Eigen::Index>(m - 1, 2 * elites * m / n + 8);
      std::nth_element(sorted_.begin(), sorted_.begin() + rank, sorted_.end());
      const double estimate = sorted_[static_cast<size_t>(rank)];
      sorted_.clear();
      for (Eigen::Index i = 0; i < n; ++i) {
        if (costs(i) <= estimate) sorted_.push_back(costs(i));
      }
      if (static_cast<Eigen::Index>(sorted_.size()) >= elites) {
        std::nth_element(sorted_.begin(), sorted_.begin() + (elites - 1), sorted_.end());
        return sorted_[static_cast<size_t>(elites - 1)];
      }
    }
    sorted_.assign(costs.data(), costs.data() + n);
    std::nth_element(sorted_.begin(), sorted_.begin() + (elites - 1), sorted_.end());
    return sorted_[static_cast<size_t>(elites - 1)];
  }

  // mean, std ← alpha·old + (1 − alpha)·(the elites' mean, population std), std ≥ min_std. Per
  // (step, action) the elites' values are read along the tape's row (in row order, so the loads
  // stream) into four partial sums, so the additions do not wait for each other.
  void UpdateDistribution(const ActionTape& tape, int elites, Eigen::MatrixXd* mean,
                          Eigen::MatrixXd* stddev) const {
    const double a = options_.alpha;
    const size_t count = elite_rows_.size();
    const Eigen::Index* rows = elite_rows_.data();
    for (int k = 0; k < tape.horizon(); ++k) {
      for (int j = 0; j < tape.nu(); ++j) {
        const double* x = tape.draw(k * tape.nu() + j);
        double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
        size_t e = 0;
        for (; e + 4 <= count; e += 4) {
          s0 += x[rows[e]];
          s1 += x[rows[e + 1]];
          s2 += x[rows[e + 2]];
          s3 += x[rows[e + 3]];
        }
        for (; e < count; ++e) s0 += x[rows[e]];
        const double m = ((s0 + s1) + (s2 + s3)) / elites;
        s0 = s1 = s2 = s3 = 0;
        for (e = 0; e + 4 <= count; e += 4) {
          const double d0 = x[rows[e]] - m, d1 = x[rows[e + 1]] - m, d2 = x[rows[e + 2]] - m,
                       d3 = x[rows[e + 3]] - m;
          s0 += d0 * d0;
          s1 += d1 * d1;
          s2 += d2 * d2;
          s3 += d3 * d3;
        }
        for (; e < count; ++e) s0 += (x[rows[e]] - m) * (x[rows[e]] - m);
        const double sd = std::sqrt(((s0 + s1) + (s2 + s3)) / elites);
        (*mean)(k, j) = a * (*mean)(k, j) + (1.0 - a) * m;
        (*stddev)(k, j) = std::max(a * (*stddev)(k, j) + (1.0 - a) * sd, options_.min_std);
      }
    }
  }

  PlannerOptions options_;
  Candidates candidates_;
  uint32_t plans_ = 0;
  Eigen::MatrixXd warm_;
  Eigen::MatrixXd guide_;     // the next plan's first mean (Guide), then cleared
  TerminalCostPtr terminal_;  // the next plan's terminal cost (Guide), then cleared
  std::vector<double> sorted_;
  std::vector<Eigen::Index> elite_rows_;
};

}  // namespace

const char* PlannerKindName(PlannerOptions::Kind kind) {
  switch (kind) {
    case PlannerOptions::Kind::kRandomShooting:
      return "random_shooting";
    case PlannerOptions::Kind::kCem:
      return "cem";
    case PlannerOptions::Kind::kIlqr:
      return "ilqr";
  }
  return "random_shooting";
}

const char* IlqrInitName(IlqrOptions::Init init) {
  return init == IlqrOptions::Init::kSampling ? "sampling" : "zero";
}

const char* IlqrWarmStartName(IlqrOptions::WarmStart w) {
  switch (w) {
    case IlqrOptions::WarmStart::kActions:
      return "actions";
    case IlqrOptions::WarmStart::kPolicy:
      return "policy";
  }
  return "actions";
}

Issue IlqrOptions::Validate() const {
  if (iterations < 1 || iterations > 100) return FieldIssue{"iterations", IntegerRange(1, 100)};
  if (line_search_steps < 1 || line_search_steps > 100) {
    return FieldIssue{"line_search_steps", IntegerRange(1, 100)};
  }
  if (!(min_step > 0 && min_step <= 1)) return FieldIssue{"min_step", "must be in (0, 1]"};
  const Regularization& r = regularization;
  if (!(r.min > 0 && std::isfinite(r.min))) {
    return FieldIssue{"regularization.min", "must be a finite number > 0"};
  }
  if (!(r.max >= r.min && std::isfinite(r.max))) {
    return FieldIssue{"regularization.max", "must be a finite number >= regularization.min"};
  }
  if (!(r.initial >= r.min && r.initial <= r.max)) {
    return FieldIssue{"regularization.initial",
                      "must be from regularization.min to regularization.max"};
  }
  if (!(r.factor > 1 && std::isfinite(r.factor))) {
    return FieldIssue{"regularization.factor", "must be a finite number > 1"};
  }
  return std::nullopt;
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
  if (kind == Kind::kIlqr) {
    if (Issue i = ilqr.Validate()) return i->Under("ilqr");
    // The backward pass needs one differentiable model: particles or members' statistics have
    // no Jacobian to follow.
    if (uncertainty != Uncertainty::kAggregate) {
      return FieldIssue{"uncertainty.mode", std::string("is ") + UncertaintyName(uncertainty) +
                                                "; the ilqr planner supports only aggregate"};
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
    case PlannerOptions::Kind::kIlqr:
      return MakeIlqrPlanner(options);
  }
  return nullptr;
}

}  // namespace sindyrl
