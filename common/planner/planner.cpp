#include "planner/planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/error.hpp"

namespace sindyrl {
namespace {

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

Eigen::MatrixXd SequenceOf(const std::vector<Eigen::MatrixXd>& actions, Eigen::Index i) {
  Eigen::MatrixXd seq(static_cast<Eigen::Index>(actions.size()), actions[0].cols());
  for (size_t k = 0; k < actions.size(); ++k)
    seq.row(static_cast<Eigen::Index>(k)) = actions[k].row(i);
  return seq;
}

// The report's planner: i.i.d. uniform sequences within bounds, first action of the cheapest.
class RandomShooting final : public Planner {
 public:
  explicit RandomShooting(const PlannerOptions& o) : options_(o), rng_(o.seed) {}

  PlanResult Plan(const DynamicsModel& model, const ControlProblem& problem,
                  const Eigen::VectorXd& x0, double t0) override {
    const int n = options_.population, h = options_.horizon;
    const Eigen::Index nu = problem.u_low.size();
    actions_.resize(static_cast<size_t>(h));
    for (auto& a : actions_) {
      a.resize(n, nu);
      for (Eigen::Index i = 0; i < n; ++i) {
        for (Eigen::Index j = 0; j < nu; ++j)
          a(i, j) = rng_.Uniform(problem.u_low(j), problem.u_high(j));
      }
    }
    EvaluateSequences(model, problem, x0, t0, actions_, &costs_, &ws_);
    const Eigen::Index best = ArgMin(costs_);
    PlanResult r;
    r.plan = SequenceOf(actions_, best < 0 ? 0 : best);
    r.action = r.plan.row(0).transpose();
    r.expected_cost = best < 0 ? std::numeric_limits<double>::infinity() : costs_(best);
    return r;
  }
  void Reset() override {}

 private:
  PlannerOptions options_;
  Rng rng_;
  std::vector<Eigen::MatrixXd> actions_;
  Eigen::VectorXd costs_;
  RolloutWorkspace ws_;
};

// Cross-entropy method: Gaussian sequences around a mean warm-started from the previous plan
// (shifted one step), refit to the elites each iteration. Sample 0 is the mean itself, so a
// good warm start is never lost to sampling noise.
class Cem final : public Planner {
 public:
  explicit Cem(const PlannerOptions& o) : options_(o), rng_(o.seed) {}

  PlanResult Plan(const DynamicsModel& model, const ControlProblem& problem,
                  const Eigen::VectorXd& x0, double t0) override {
    const int n = options_.population, h = options_.horizon;
    const Eigen::Index nu = problem.u_low.size();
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

    actions_.resize(static_cast<size_t>(h));
    for (auto& a : actions_) a.resize(n, nu);
    Eigen::MatrixXd best_plan = mean;
    double best_cost = std::numeric_limits<double>::infinity();
    std::vector<Eigen::Index> order(static_cast<size_t>(n));

    for (int it = 0; it < options_.iterations; ++it) {
      for (int k = 0; k < h; ++k) {
        Eigen::MatrixXd& a = actions_[static_cast<size_t>(k)];
        a.row(0) = mean.row(k);
        for (Eigen::Index i = 1; i < n; ++i) {
          for (Eigen::Index j = 0; j < nu; ++j) {
            a(i, j) = std::clamp(rng_.Normal(mean(k, j), stddev(k, j)), lo(j), hi(j));
          }
        }
      }
      EvaluateSequences(model, problem, x0, t0, actions_, &costs_, &ws_);
      std::iota(order.begin(), order.end(), 0);
      std::stable_sort(order.begin(), order.end(),
                       [&](Eigen::Index a, Eigen::Index b) { return costs_(a) < costs_(b); });
      if (costs_(order[0]) < best_cost) {
        best_cost = costs_(order[0]);
        best_plan = SequenceOf(actions_, order[0]);
      }
      for (int k = 0; k < h; ++k) {
        const Eigen::MatrixXd& a = actions_[static_cast<size_t>(k)];
        Eigen::RowVectorXd m = Eigen::RowVectorXd::Zero(nu), s = Eigen::RowVectorXd::Zero(nu);
        for (int e = 0; e < elites; ++e) m += a.row(order[static_cast<size_t>(e)]);
        m /= elites;
        for (int e = 0; e < elites; ++e) {
          s += (a.row(order[static_cast<size_t>(e)]) - m).array().square().matrix();
        }
        s = (s / elites).cwiseSqrt();
        mean.row(k) = options_.alpha * mean.row(k) + (1.0 - options_.alpha) * m;
        stddev.row(k) = (options_.alpha * stddev.row(k) + (1.0 - options_.alpha) * s)
                            .cwiseMax(options_.min_std);
      }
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
  PlannerOptions options_;
  Rng rng_;
  Eigen::MatrixXd warm_;
  std::vector<Eigen::MatrixXd> actions_;
  Eigen::VectorXd costs_;
  RolloutWorkspace ws_;
};

}  // namespace

const char* PlannerKindName(PlannerOptions::Kind kind) {
  return kind == PlannerOptions::Kind::kCem ? "cem" : "random_shooting";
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
