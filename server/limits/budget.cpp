#include "limits/budget.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/error.hpp"
#include "planner/planner_kinds.hpp"

namespace sindyrl {
namespace {

[[noreturn]] void Unsupported(const std::string& what, int64_t value, int64_t limit) {
  ThrowInvalid(what + " is " + std::to_string(value) + "; at most " + std::to_string(limit) +
               " are supported");
}

[[noreturn]] void Exhausted(const std::string& what, int64_t value, int64_t limit,
                            const char* flag) {
  throw Error(ErrorCode::kResourceExhausted, what + " is " + std::to_string(value) +
                                                 "; this daemon allows at most " +
                                                 std::to_string(limit) + " (" + flag + ")");
}

// A count for a message: exact below 2^53, else in scientific notation.
std::string Count(double v) {
  if (v < 9007199254740992.0) return std::to_string(static_cast<long long>(v));
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

// The rows each ensemble member is fit on at worst: the window is at most buffer.capacity.
int64_t MemberRows(const EnsembleOptions& e, int64_t window) {
  if (!e.bagging) return window;
  int64_t subset = e.n_subset.value_or(
      e.replace ? window : static_cast<int64_t>(0.6 * static_cast<double>(window)));
  if (!e.replace) subset = std::min(subset, window);
  return std::max<int64_t>(subset, 1);
}

// The copies each candidate is rolled out as (planner/rollout.cpp, MakeUncertaintyBatch).
int64_t PlanCopies(const SessionConfig& c) {
  if (!c.model.ensemble) return 1;
  const int64_t members = c.model.ensemble->n_models;
  const int64_t particles = c.planner.particles;
  switch (c.planner.uncertainty) {
    case Uncertainty::kAggregate:
      return 1;
    case Uncertainty::kTsInf:
      return std::min(members, particles);
    case Uncertainty::kTs1:
      return particles;
    case Uncertainty::kMeanStd:
      return members;
  }
  return 1;
}

void CheckPlan(const SessionConfig& c) {
  const int64_t population = c.planner.population;
  const int64_t work = population * c.planner.horizon;
  if (work > kMaxPlanWork) Unsupported("planner.population × planner.horizon", work, kMaxPlanWork);
  if (!IsSparse(c.model.kind)) return;
  const auto features = static_cast<int64_t>(c.library_features());
  const int64_t feature_work = population * features;
  if (feature_work > kMaxPlanFeatureWork) {
    ThrowInvalid("planner.population × the library's " + std::to_string(features) +
                 " features is " + std::to_string(feature_work) + "; at most " +
                 std::to_string(kMaxPlanFeatureWork) + " are supported");
  }
}

void CheckLibrary(const SessionConfig& c) {
  const double count = c.library_features();
  if (count > kMaxFeatures) {
    const int variables = c.state_dim() + c.action_dim();
    ThrowInvalid("model.library gives " + std::to_string(static_cast<long long>(count)) +
                 " features over " + std::to_string(variables) + " variables; at most " +
                 std::to_string(kMaxFeatures) + " are supported (lower polynomial_degree)");
  }
}

// Memory and CPU of one network, of the model history and of one fit or plan.
void CheckNn(const SessionConfig& c) {
  const NnOptions& nn = c.model.nn;
  const int64_t params = ParameterCount(c.nn_layers());
  const std::string what =
      "model.nn.hidden gives a network of " + std::to_string(params) + " parameters";
  if (params > kMaxNetworkParameters) {
    ThrowInvalid(what + "; at most " + std::to_string(kMaxNetworkParameters) + " are supported");
  }
  if (params * c.history_limit > kMaxHistoryParameters) {
    ThrowInvalid(what + ", and history_limit " + std::to_string(c.history_limit) +
                 " keeps that many copies; at most " + std::to_string(kMaxHistoryParameters) +
                 " parameters in all are supported (lower history_limit)");
  }
  const bool first = nn.first_steps >= nn.steps;
  const int64_t fit = static_cast<int64_t>(first ? nn.first_steps : nn.steps) * nn.batch_size;
  if (fit > kMaxNnFitWork / params) {
    ThrowInvalid(std::string(first ? "model.nn.first_steps" : "model.nn.steps") +
                 " × model.nn.batch_size × the network's " + std::to_string(params) +
                 " parameters is over " + std::to_string(kMaxNnFitWork) +
                 ", the most one fit may cost");
  }
  const int64_t plan = static_cast<int64_t>(c.planner.population) * c.planner.horizon;
  if (plan > kMaxPlanNnWork / params) {
    ThrowInvalid("planner.population × planner.horizon × the network's " + std::to_string(params) +
                 " parameters is over " + std::to_string(kMaxPlanNnWork) +
                 ", the most one plan may cost");
  }
}

void CheckDqn(const SessionConfig& c) {
  const DqnOptions& d = c.agent.dqn;
  const int64_t params = ParameterCount(c.dqn_layers());
  if (params > kMaxNetworkParameters) {
    ThrowInvalid("agent.hidden gives a Q-network of " + std::to_string(params) +
                 " parameters; at most " + std::to_string(kMaxNetworkParameters) +
                 " are supported");
  }
  if (params * d.batch_size > kMaxDqnStepWork) {
    ThrowInvalid("agent.batch_size × the Q-network's " + std::to_string(params) +
                 " parameters is " + std::to_string(params * d.batch_size) + "; at most " +
                 std::to_string(kMaxDqnStepWork) + " (one gradient step per transition)");
  }
  const int64_t replay = d.buffer_capacity * c.dqn_observation_size();
  if (replay > kMaxDqnReplayValues) {
    ThrowInvalid("agent.buffer_capacity × the observation's " +
                 std::to_string(c.dqn_observation_size()) + " values is " + std::to_string(replay) +
                 "; at most " + std::to_string(kMaxDqnReplayValues) + " are supported");
  }
}

// The dyna policy's network and value network, as their layer sizes.
std::vector<int> PolicyLayers(const SessionConfig& c) {
  std::vector<int> sizes{c.state_dim()};
  const std::vector<int>& hidden = c.agent.dyna.trainer.policy.hidden;
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(c.action_dim());
  return sizes;
}

int64_t ValueParameters(const SessionConfig& c) {
  const PolicyTrainerOptions& t = c.agent.dyna.trainer;
  if (t.kind != PolicyTrainerOptions::Kind::kPpo) return 0;
  std::vector<int> sizes{c.state_dim()};
  sizes.insert(sizes.end(), t.ppo.value_hidden.begin(), t.ppo.value_hidden.end());
  sizes.push_back(1);
  return ParameterCount(sizes);
}

// One model step of a rollout, as PlanCost counts a row-step.
double ModelStepCost(const SessionConfig& c) {
  const double step = IsSparse(c.model.kind) ? c.library_features() * c.state_dim()
                                             : static_cast<double>(ParameterCount(c.nn_layers()));
  const double stages = c.planner.integrator == Integrator::kRk4 ? 4 : 1;
  return stages * (step + static_cast<double>(kPlanStepOverhead));
}

void CheckDyna(const SessionConfig& c) {
  const int64_t params = ParameterCount(PolicyLayers(c));
  if (params > kMaxNetworkParameters) {
    ThrowInvalid("agent.policy.hidden gives a policy network of " + std::to_string(params) +
                 " parameters; at most " + std::to_string(kMaxNetworkParameters) +
                 " are supported");
  }
  const double features = c.agent.dyna.sparse.library.CountFeatures(c.state_dim());
  if (features > kMaxFeatures) {
    ThrowInvalid("agent.policy.sparse.library gives " + Count(features) + " features over " +
                 std::to_string(c.state_dim()) + " states; at most " +
                 std::to_string(kMaxFeatures) + " are supported (lower polynomial_degree)");
  }
}

}  // namespace

double TrainCost(const SessionConfig& c) {
  if (c.agent.kind != AgentKind::kDyna) return 0;
  const PolicyTrainerOptions& t = c.agent.dyna.trainer;
  const double policy = static_cast<double>(ParameterCount(PolicyLayers(c)));
  const double model = ModelStepCost(c);
  double per_step;
  if (t.kind == PolicyTrainerOptions::Kind::kPpo) {
    const double nets = policy + static_cast<double>(ValueParameters(c));
    per_step = model + nets * (1.0 + 3.0 * t.ppo.epochs);
  } else {
    per_step = 3.0 * policy + model * (1.0 + c.state_dim() + c.action_dim());
  }
  return static_cast<double>(c.agent.dyna.steps_per_fit) * per_step;
}

void CheckSupported(const SessionConfig& c) {
  if (c.state_dim() > kMaxVariables) {
    Unsupported("the number of state_names", c.state_dim(), kMaxVariables);
  }
  if (c.action_dim() > kMaxVariables) {
    Unsupported("the number of action_names", c.action_dim(), kMaxVariables);
  }
  if (c.buffer_capacity > kMaxBufferCapacity) {
    Unsupported("buffer.capacity", c.buffer_capacity, kMaxBufferCapacity);
  }
  if (c.model.ensemble && c.model.ensemble->n_subset && *c.model.ensemble->n_subset > kMaxSubset) {
    Unsupported("model.ensemble.n_subset", *c.model.ensemble->n_subset, kMaxSubset);
  }
  if (c.refit.every > kMaxRefitEvery) Unsupported("refit.every", c.refit.every, kMaxRefitEvery);
  if (c.refit.window > kMaxBufferCapacity) {
    Unsupported("refit.window", c.refit.window, kMaxBufferCapacity);
  }
  if (c.refit.min_samples > kMaxBufferCapacity) {
    Unsupported("refit.min_samples", c.refit.min_samples, kMaxBufferCapacity);
  }
  if (c.history_limit > kMaxHistoryLimit) {
    Unsupported("history_limit", c.history_limit, kMaxHistoryLimit);
  }
  if (static_cast<int64_t>(c.cost.terms().size()) > kMaxCostTerms) {
    Unsupported("the number of cost.terms", static_cast<int64_t>(c.cost.terms().size()),
                kMaxCostTerms);
  }
  // A dqn session does not use model or planner, but keeps them: they are bounded the same way.
  if (IsSparse(c.model.kind)) {
    CheckLibrary(c);
    CheckPlan(c);
  } else {
    CheckPlan(c);
    CheckNn(c);
  }
  if (c.agent.kind == AgentKind::kDqn) CheckDqn(c);
  if (c.agent.kind == AgentKind::kDyna) CheckDyna(c);
}

int64_t PlanBudget(const SessionConfig& c) {
  return PlannerKindOf(c.planner.kind).plan_budget(c.planner, c.state_dim(), c.action_dim());
}

double PlanCost(const SessionConfig& c) {
  const double step = IsSparse(c.model.kind) ? c.library_features() * c.state_dim()
                                             : static_cast<double>(ParameterCount(c.nn_layers()));
  const double stages = c.planner.integrator == Integrator::kRk4 ? 4 : 1;
  return static_cast<double>(PlanBudget(c)) * static_cast<double>(PlanCopies(c)) * stages *
         (step + static_cast<double>(kPlanStepOverhead));
}

double FitCells(const SessionConfig& c, const std::vector<std::vector<int64_t>>* member_rows) {
  if (!IsSparse(c.model.kind)) return 0;
  const double features = c.library_features();
  const int64_t window = c.buffer_capacity;
  double rows = static_cast<double>(window);
  if (member_rows && !member_rows->empty()) {
    for (const auto& list : *member_rows) rows += static_cast<double>(list.size());
  } else if (c.model.ensemble) {
    rows += static_cast<double>(c.model.ensemble->n_models) *
            static_cast<double>(MemberRows(*c.model.ensemble, window));
  }
  return rows * features;
}

void CheckSessionLimits(const SessionConfig& c, const SessionLimits& limits) {
  if (c.buffer_capacity > limits.max_buffer_capacity) {
    Exhausted("buffer.capacity", c.buffer_capacity, limits.max_buffer_capacity,
              "--max-buffer-capacity");
  }
  if (c.agent.kind == AgentKind::kDqn && c.agent.dqn.buffer_capacity > limits.max_buffer_capacity) {
    Exhausted("agent.buffer_capacity", c.agent.dqn.buffer_capacity, limits.max_buffer_capacity,
              "--max-buffer-capacity");
  }
  const int64_t budget = PlanBudget(c);
  if (budget > limits.max_plan_budget) {
    Exhausted(PlannerKindOf(c.planner.kind).budget_terms, budget, limits.max_plan_budget,
              "--max-plan-budget");
  }
  if (const double cost = PlanCost(c); cost > static_cast<double>(limits.max_plan_cost)) {
    std::string what = PlannerKindOf(c.planner.kind).cost_terms;
    if (PlanCopies(c) > 1)
      what += " × the planner.uncertainty copies (" + Count(PlanCopies(c)) + ")";
    if (c.planner.integrator == Integrator::kRk4) what += " × 4 rk4 stages";
    what += IsSparse(c.model.kind)
                ? " × (the library's " + Count(c.library_features()) + " features × " +
                      std::to_string(c.state_dim()) + " states + " +
                      std::to_string(kPlanStepOverhead) + ")"
                : " × (the network's " + std::to_string(ParameterCount(c.nn_layers())) +
                      " parameters + " + std::to_string(kPlanStepOverhead) + ")";
    throw Error(ErrorCode::kResourceExhausted,
                what + " is " + Count(cost) + "; this daemon allows at most " +
                    std::to_string(limits.max_plan_cost) + " per act (--max-plan-cost)");
  }
  if (const double cells = FitCells(c); cells > static_cast<double>(limits.max_fit_cells)) {
    std::string what = "buffer.capacity";
    if (c.model.ensemble) {
      what += " + model.ensemble.n_models × the rows of each (" +
              Count(static_cast<double>(MemberRows(*c.model.ensemble, c.buffer_capacity))) +
              ", model.ensemble.n_subset)";
    }
    throw Error(ErrorCode::kResourceExhausted,
                "(" + what + ") × the library's " + Count(c.library_features()) + " features is " +
                    Count(cells) +
                    " design-matrix values for one fit; this daemon allows at most " +
                    std::to_string(limits.max_fit_cells) + " (--max-fit-cells)");
  }
  if (c.history_limit > limits.max_history) {
    Exhausted("history_limit", c.history_limit, limits.max_history, "--max-history");
  }
  if (const double cost = TrainCost(c); cost > static_cast<double>(limits.max_train_cost)) {
    const PolicyTrainerOptions& t = c.agent.dyna.trainer;
    const std::string model = "the model step's " + Count(ModelStepCost(c));
    const std::string policy = Count(static_cast<double>(ParameterCount(PolicyLayers(c))));
    const std::string per_step =
        t.kind == PolicyTrainerOptions::Kind::kPpo
            ? model + " + (1 + 3 × " + std::to_string(t.ppo.epochs) +
                  " agent.policy.ppo.epochs) × the policy and value networks' " +
                  Count(static_cast<double>(ParameterCount(PolicyLayers(c)) + ValueParameters(c))) +
                  " parameters"
            : "3 × the policy network's " + policy + " parameters + " + model + " × (1 + " +
                  std::to_string(c.state_dim() + c.action_dim()) + " states and actions)";
    throw Error(ErrorCode::kResourceExhausted,
                "agent.policy.steps_per_fit × (" + per_step + ") is " + Count(cost) +
                    "; this daemon allows at most " + std::to_string(limits.max_train_cost) +
                    " per training (--max-train-cost)");
  }
}

void CheckRefitRows(const SessionConfig& c, const std::vector<std::vector<int64_t>>& rows,
                    const SessionLimits& limits) {
  if (rows.empty() || !c.model.ensemble) return;  // the fit itself says what is wrong
  const int n_models = c.model.ensemble->n_models;
  if (static_cast<int64_t>(rows.size()) > n_models) {
    ThrowInvalid("ensemble.rows holds " + std::to_string(rows.size()) +
                 " lists; this session's ensemble has " + std::to_string(n_models) + " members");
  }
  // A member is never fit on more rows than this session's own draws could give it.
  const int64_t most = std::max(c.buffer_capacity, c.model.ensemble->n_subset.value_or(0));
  for (size_t m = 0; m < rows.size(); ++m) {
    if (static_cast<int64_t>(rows[m].size()) > most) {
      ThrowInvalid("ensemble.rows[" + std::to_string(m) + "] lists " +
                   std::to_string(rows[m].size()) +
                   " rows; a member of this session is fit on at "
                   "most " +
                   std::to_string(most) + " (buffer.capacity, model.ensemble.n_subset)");
    }
  }
  if (const double cells = FitCells(c, &rows); cells > static_cast<double>(limits.max_fit_cells)) {
    throw Error(ErrorCode::kResourceExhausted,
                "(buffer.capacity + the rows listed in ensemble.rows) × the library's " +
                    Count(c.library_features()) + " features is " + Count(cells) +
                    " design-matrix values for this fit; this daemon allows at most " +
                    std::to_string(limits.max_fit_cells) + " (--max-fit-cells)");
  }
}

}  // namespace sindyrl
