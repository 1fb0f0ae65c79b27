// The uncertainty modes' copies of the candidates and the candidate costs from the copies'
// (planner.hpp, "uncertainty"): which members roll which copies, and how their costs combine.

#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "planner/planner.hpp"

namespace sindyrl {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

UncertaintyBatch MakeUncertaintyBatch(Uncertainty mode, int members, int particles,
                                      const DrawStream& member_draws) {
  UncertaintyBatch u;
  u.batch.member_draws = member_draws;
  u.mode = members > 0 ? mode : Uncertainty::kAggregate;
  switch (u.mode) {
    case Uncertainty::kAggregate:
      u.batch.members = {kAggregateMember};
      u.weights = {1.0};
      break;
    case Uncertainty::kTsInf:
      for (int m = 0; m < members && m < particles; ++m) {
        u.batch.members.push_back(m);
        // Particles p ≡ m (mod members), p < particles.
        u.weights.push_back(static_cast<double>((particles - 1 - m) / members + 1));
      }
      break;
    case Uncertainty::kTs1:
      u.batch.members.assign(static_cast<size_t>(particles), kDrawnMember);
      u.weights.assign(static_cast<size_t>(particles), 1.0);
      break;
    case Uncertainty::kMeanStd:
      for (int m = 0; m < members; ++m) u.batch.members.push_back(m);
      u.weights.assign(static_cast<size_t>(members), 1.0);
      break;
  }
  return u;
}

void AggregateCosts(const Eigen::MatrixXd& copy_costs, const UncertaintyBatch& batch, double kappa,
                    DivergencePolicy policy, Eigen::VectorXd* costs) {
  const Eigen::Index n = copy_costs.rows(), copies = copy_costs.cols();
  if (copies != static_cast<Eigen::Index>(batch.weights.size())) {
    throw Error(ErrorCode::kInternal, "AggregateCosts: one weight per copy");
  }
  costs->resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    double weight = 0.0, sum = 0.0;
    bool diverged = false;
    for (Eigen::Index s = 0; s < copies; ++s) {
      const double c = copy_costs(i, s);
      if (!std::isfinite(c)) {
        diverged = true;
        continue;
      }
      weight += batch.weights[static_cast<size_t>(s)];
      sum += batch.weights[static_cast<size_t>(s)] * c;
    }
    if ((diverged && policy == DivergencePolicy::kAnyDiverged) || weight == 0.0) {
      (*costs)(i) = kInf;
      continue;
    }
    const double mean = sum / weight;
    if (batch.mode != Uncertainty::kMeanStd) {
      (*costs)(i) = mean;
      continue;
    }
    double ss = 0.0;
    for (Eigen::Index s = 0; s < copies; ++s) {
      const double c = copy_costs(i, s);
      if (std::isfinite(c)) ss += batch.weights[static_cast<size_t>(s)] * (c - mean) * (c - mean);
    }
    const double cost = mean + kappa * std::sqrt(ss / weight);
    (*costs)(i) = std::isfinite(cost) ? cost : kInf;
  }
}

}  // namespace sindyrl
