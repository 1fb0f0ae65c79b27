#include "shared.hpp"

#include <algorithm>
#include <cmath>

namespace sindyrl {

using nlohmann::json;

double Environment::Clip(double u) const { return std::clamp(u, u_low(), u_high()); }

Eigen::VectorXd Environment::ObserveNoisy(const Eigen::VectorXd& x, double sigma, Rng* rng) const {
  Eigen::VectorXd o = Observe(x);
  if (sigma > 0.0) {
    for (Eigen::Index i = 0; i < o.size(); ++i) o(i) += sigma * rng->Normal();
  }
  return o;
}

json Environment::SessionProblem() const {
  return WriteSessionProblem(name(), observation_names(), action_names(), Problem());
}

namespace envs {

json UprightMetrics(const Trajectory& tr, const std::function<double(int)>& error,
                    const std::function<bool(int)>& up) {
  const int n = tr.steps();
  const int tail = std::min(100, n);
  bool success = n > 0;
  double tail_max = 0.0;
  for (int k = n - tail + 1; k <= n; ++k) {
    success = success && up(k);
    tail_max = std::max(tail_max, error(k));
  }
  json from = nullptr;
  if (n > 0 && up(n)) {
    int k = n;
    while (k > 1 && up(k - 1)) --k;
    from = k;
  }
  return {{"success", success}, {"upright_from_step", from}, {"last100_max_error", tail_max}};
}

double Return(const Environment& env, const Trajectory& tr) {
  double ret = 0.0;
  for (int k = 0; k < tr.steps(); ++k) ret -= env.StageCost(tr.x[k], tr.u[k], tr.t[k]);
  return ret;
}

PlannerOptions RandomShooting(int population, int horizon) {
  PlannerOptions p;
  p.kind = PlannerOptions::Kind::kRandomShooting;
  p.population = population;
  p.horizon = horizon;
  return p;
}

PlannerOptions IlqrPlanner(int horizon, int iterations) {
  PlannerOptions p;
  p.kind = PlannerOptions::Kind::kIlqr;
  p.horizon = horizon;
  p.ilqr.iterations = iterations;
  return p;
}

PlannerOptions CemPlanner(int population, int horizon, int iterations) {
  PlannerOptions p;
  p.kind = PlannerOptions::Kind::kCem;
  p.population = population;
  p.horizon = horizon;
  p.cem.iterations = iterations;
  return p;
}

EnvDefaults AngleEnvDefaults(double noise) {
  EnvDefaults d;
  d.noise = noise;
  d.planner = PlannerOptions::Kind::kRandomShooting;
  d.random_shooting = RandomShooting(500, 30);
  d.cem = CemPlanner(200, 30, 5);  // the benchmark definition's reference figure
  d.library_degree = 2;
  d.threshold = 0.05;
  d.refit_every = 10;
  d.refit_window = 400;
  d.min_samples = 50;
  d.offline_transitions = 100;
  return d;
}

Eigen::VectorXd AngleObservation(const Eigen::VectorXd& x) {
  Eigen::VectorXd o(3);
  o << std::cos(x(0)), std::sin(x(0)), x(1);
  return o;
}

CostTerm AngleTerm(int cos_index, double target, double weight) {
  CostTerm t;
  t.kind = CostTerm::Kind::kAngle;
  t.index = cos_index;
  t.sin_index = cos_index + 1;
  t.target = target;
  t.weight = weight;
  return t;
}

CostTerm StateTerm(int index, double weight) {
  CostTerm t;
  t.kind = CostTerm::Kind::kState;
  t.index = index;
  t.weight = weight;
  return t;
}

CostTerm ActionTerm(double weight) {
  CostTerm t;
  t.kind = CostTerm::Kind::kAction;
  t.index = 0;
  t.weight = weight;
  return t;
}

ControlProblem AngleControlProblem(double dt, double u_max, double target) {
  ControlProblem p;
  p.dt = dt;
  p.u_low = Eigen::VectorXd::Constant(1, -u_max);
  p.u_high = Eigen::VectorXd::Constant(1, u_max);
  p.angles = {AnglePair{0, 1}};
  p.cost = Cost({AngleTerm(0, target, 1.0), StateTerm(2, 0.1), ActionTerm(0.001)});
  return p;
}

}  // namespace envs
}  // namespace sindyrl
