#include "planner/cem.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "planner/candidates.hpp"

namespace sindyrl {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

class Cem final : public Planner {
 public:
  explicit Cem(const PlannerOptions& o) : options_(o), candidates_(options_) {}

  PlanResult Plan(const DynamicsModel& model, const ControlProblem& problem,
                  const Eigen::VectorXd& x0, double t0) override {
    const uint32_t plan = plans_++;
    const int n = options_.population, h = options_.horizon;
    const int nu = static_cast<int>(problem.u_low.size());
    const Eigen::RowVectorXd lo = problem.u_low.transpose(), hi = problem.u_high.transpose();
    const int elites =
        options_.cem.elites > 0 ? std::min(options_.cem.elites, n) : std::max(2, n / 10);

    Eigen::MatrixXd mean(h, nu);
    if (guide_.rows() == h && guide_.cols() == nu) {
      mean = guide_;
    } else if (warm_.rows() == h && warm_.cols() == nu) {
      mean.topRows(h - 1) = warm_.bottomRows(h - 1);
      mean.row(h - 1) = warm_.row(h - 1);
    } else {
      mean = (0.5 * (lo + hi)).replicate(h, 1);
    }
    Eigen::MatrixXd stddev = (options_.cem.init_std * (hi - lo)).replicate(h, 1);

    ActionTape& tape = candidates_.tape();
    tape.Resize(n, h, nu);
    Eigen::MatrixXd best_plan = mean;
    double best_cost = kInf;
    for (int it = 0; it < options_.cem.iterations; ++it) {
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
    const double a = options_.cem.alpha;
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
        (*stddev)(k, j) = std::max(a * (*stddev)(k, j) + (1.0 - a) * sd, options_.cem.min_std);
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

std::unique_ptr<Planner> MakeCemPlanner(const PlannerOptions& options) {
  return std::make_unique<Cem>(options);
}

}  // namespace sindyrl
