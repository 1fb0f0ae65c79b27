#include "planner/planner.hpp"

#include <cmath>

#include "core/error.hpp"
#include "planner/planner_kinds.hpp"

namespace sindyrl {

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

Issue CemOptions::Validate(int population) const {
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
  return std::nullopt;
}

Issue PlannerOptions::Validate() const {
  if (horizon < 1 || horizon > 1000) return FieldIssue{"horizon", IntegerRange(1, 1000)};
  if (population < 1 || population > 1000000) {
    return FieldIssue{"population", IntegerRange(1, 1000000)};
  }
  // The kind's own options (its row's validate).
  if (Issue i = PlannerKindOf(kind).validate(*this)) return i;
  if (particles < 1 || particles > 1000) {
    return FieldIssue{"uncertainty.particles", IntegerRange(1, 1000)};
  }
  if (!(kappa >= 0 && std::isfinite(kappa))) {
    return FieldIssue{"uncertainty.kappa", "must be a finite number >= 0"};
  }
  return std::nullopt;
}

}  // namespace sindyrl
