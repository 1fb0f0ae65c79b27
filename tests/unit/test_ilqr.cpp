// The iLQR planner: the box QP's known answers, the finite-horizon Riccati recursion on a
// linear-quadratic problem, a monotone cost, the bounds, determinism, the pendulum's swing-up,
// and every model kind through a session (the plan's states are predict's).

#include <catch2/catch.hpp>
#include <cmath>

#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "model/sparse_model.hpp"
#include "planner/ilqr.hpp"
#include "session/session.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;

constexpr double kG = 9.81, kB = 0.1;  // the pendulum (docs/environments.md)

std::shared_ptr<const SparseModel> MakeModel(const LibraryOptions& lib, const Names& states,
                                             const Names& actions, Eigen::MatrixXd coef) {
  Names vars = states;
  vars.insert(vars.end(), actions.begin(), actions.end());
  FeatureLibrary library(lib, vars);
  REQUIRE(coef.cols() == library.size());
  FitResult fit;
  fit.coefficients = std::move(coef);
  fit.support = (fit.coefficients.array() != 0.0).matrix();
  fit.nonzero = static_cast<int>(fit.support.count());
  fit.rmse = Eigen::VectorXd::Zero(fit.coefficients.rows());
  return std::make_shared<const SparseModel>(ModelKind::kSindy, std::move(library),
                                             static_cast<int>(states.size()),
                                             static_cast<int>(actions.size()), std::move(fit));
}

// The pendulum's true model (cos θ, sin θ, θ̇) as Θ·Ξᵀ.
std::shared_ptr<const SparseModel> TruePendulum() {
  LibraryOptions lib;
  lib.polynomial_degree = 2;
  const FeatureLibrary library(lib, {"c", "s", "w", "u"});
  const Names names = library.names();
  const auto column = [&](const std::string& name) {
    return static_cast<Eigen::Index>(std::find(names.begin(), names.end(), name) - names.begin());
  };
  Eigen::MatrixXd coef = Eigen::MatrixXd::Zero(3, library.size());
  coef(0, column("s w")) = -1.0;
  coef(1, column("c w")) = 1.0;
  coef(2, column("w")) = -kB;
  coef(2, column("s")) = -kG;
  coef(2, column("u")) = 1.0;
  return MakeModel(lib, {"c", "s", "w"}, {"u"}, coef);
}

// ṗ = v, v̇ = u + 0.3·p (an unstable double integrator) over (1, p, v, u).
std::shared_ptr<const SparseModel> LinearModel() {
  Eigen::MatrixXd coef(2, 4);
  coef << 0, 0, 1, 0,  //
      0, 0.3, 0, 1;
  LibraryOptions lib;
  lib.polynomial_degree = 1;
  return MakeModel(lib, {"p", "v"}, {"u"}, coef);
}

CostTerm Term(CostTerm::Kind kind, int index, double weight, double target = 0.0) {
  CostTerm t;
  t.kind = kind;
  t.index = index;
  t.weight = weight;
  t.target = target;
  return t;
}

ControlProblem PendulumProblem(double u_max) {
  ControlProblem problem;
  problem.dt = 0.05;
  problem.u_low = Eigen::VectorXd::Constant(1, -u_max);
  problem.u_high = Eigen::VectorXd::Constant(1, u_max);
  problem.angles = {AnglePair{0, 1}};
  CostTerm angle = Term(CostTerm::Kind::kAngle, 0, 1.0, M_PI);
  angle.sin_index = 1;
  problem.cost =
      Cost({angle, Term(CostTerm::Kind::kState, 2, 0.1), Term(CostTerm::Kind::kAction, 0, 0.001)});
  return problem;
}

PlannerOptions IlqrOptionsWith(int horizon, int iterations, Integrator integrator) {
  PlannerOptions o;
  o.kind = PlannerOptions::Kind::kIlqr;
  o.horizon = horizon;
  o.ilqr.iterations = iterations;
  o.integrator = integrator;
  REQUIRE_FALSE(o.Validate());
  return o;
}

// The true pendulum between control steps: 10 Euler substeps of its RHS, u held.
Eigen::VectorXd SimulatePendulum(Eigen::VectorXd x, double u, double dt) {
  for (int s = 0; s < 10; ++s) {
    Eigen::VectorXd d(3);
    d << -x(1) * x(2), x(0) * x(2), -kB * x(2) - kG * x(1) + u;
    x += (dt / 10) * d;
  }
  return x;
}

TEST_CASE("ilqr: the box QP's known answers", "[ilqr]") {
  Eigen::Matrix2d h;
  h << 2.0, 0.5, 0.5, 1.0;
  const Eigen::Vector2d g(-1.0, 0.5);
  const Eigen::Vector2d big(1e9, 1e9);
  // Inside the box: the Newton point −H⁻¹g.
  const BoxQpResult inside = SolveBoxQp(h, g, -big, big, Eigen::Vector2d::Zero());
  REQUIRE(inside.ok);
  CHECK((inside.x - (-h.ldlt().solve(g))).norm() <= 1e-12);
  CHECK(inside.free == std::vector<bool>{true, true});
  // x_0 ≤ 0.1 is active: x_0 = 0.1, x_1 minimises with x_0 held (h11·x_1 = −(g_1 + h10·x_0)).
  const BoxQpResult clamped =
      SolveBoxQp(h, g, -big, Eigen::Vector2d(0.1, 1e9), Eigen::Vector2d::Zero());
  REQUIRE(clamped.ok);
  CHECK(clamped.x(0) == 0.1);
  CHECK(clamped.x(1) == Approx(-(0.5 + 0.5 * 0.1) / 1.0).epsilon(1e-12));
  CHECK(clamped.free == std::vector<bool>{false, true});
  // An indefinite H on the free set is refused.
  Eigen::Matrix2d bad;
  bad << 1.0, 0.0, 0.0, -1.0;
  CHECK_FALSE(SolveBoxQp(bad, g, -big, big, Eigen::Vector2d::Zero()).ok);
}

TEST_CASE("ilqr: on a linear-quadratic problem one iteration is the Riccati recursion's answer",
          "[ilqr]") {
  const Integrator integrator = GENERATE(Integrator::kEuler, Integrator::kRk4);
  CAPTURE(IntegratorName(integrator));
  const auto model = LinearModel();
  ControlProblem problem;
  problem.dt = 0.1;
  problem.u_low = Eigen::VectorXd::Constant(1, -1e6);
  problem.u_high = Eigen::VectorXd::Constant(1, 1e6);
  problem.cost =
      Cost({Term(CostTerm::Kind::kState, 0, 1.0, 0.5), Term(CostTerm::Kind::kState, 1, 0.2),
            Term(CostTerm::Kind::kAction, 0, 0.05)});
  PlannerOptions o = IlqrOptionsWith(15, 1, integrator);
  o.ilqr.line_search_steps = 1;  // α = 1: the LQ problem's exact step
  o.ilqr.regularization.initial = o.ilqr.regularization.min = 1e-13;
  const Eigen::VectorXd x0 = Eigen::Vector2d(1.0, -0.5);
  const PlanResult plan = MakePlanner(o)->Plan(*model, problem, x0, 0.0);
  REQUIRE(plan.gains.size() == 15);

  // The step's (A, B): the linear model's Euler or RK4 map.
  Eigen::Matrix2d ac;
  ac << 0, 1, 0.3, 0;
  const Eigen::Vector2d bc(0, 1);
  const double dt = problem.dt;
  Eigen::Matrix2d a = Eigen::Matrix2d::Identity() + dt * ac;
  Eigen::Vector2d b = dt * bc;
  if (integrator == Integrator::kRk4) {
    const Eigen::Matrix2d a2 = ac * ac, a3 = a2 * ac, a4 = a3 * ac;
    a = Eigen::Matrix2d::Identity() + dt * ac + dt * dt / 2 * a2 + dt * dt * dt / 6 * a3 +
        dt * dt * dt * dt / 24 * a4;
    b = (dt * Eigen::Matrix2d::Identity() + dt * dt / 2 * ac + dt * dt * dt / 6 * a2 +
         dt * dt * dt * dt / 24 * a3) *
        bc;
  }
  // ℓ = (x − x*)ᵀ·Q/2·(x − x*) + uᵀ·R/2·u; the finite-horizon recursion from P_H = 0.
  const Eigen::Matrix2d q = Eigen::Vector2d(2.0, 0.4).asDiagonal();
  const double r = 0.1;
  Eigen::Matrix2d p = Eigen::Matrix2d::Zero();
  std::vector<Eigen::RowVector2d> gains(15);
  for (int k = 14; k >= 0; --k) {
    const double s = r + b.dot(p * b);
    gains[static_cast<size_t>(k)] = -(b.transpose() * p * a) / s;
    p = q + a.transpose() * p * a + a.transpose() * p * b * gains[static_cast<size_t>(k)];
  }
  for (size_t k = 0; k < 15; ++k) {
    CAPTURE(k);
    CHECK((plan.gains[k] - gains[k]).cwiseAbs().maxCoeff() <=
          1e-9 * (1.0 + gains[k].cwiseAbs().maxCoeff()));
  }
  // The gains are the closed loop's response: the first action planned from a perturbed start,
  // differenced, is K_0's column (the problem is LQ, so the difference is exact up to rounding).
  const double eps = 1e-4;
  for (int i = 0; i < 2; ++i) {
    Eigen::VectorXd xp = x0, xm = x0;
    xp(i) += eps;
    xm(i) -= eps;
    const double up = MakePlanner(o)->Plan(*model, problem, xp, 0.0).action(0);
    const double um = MakePlanner(o)->Plan(*model, problem, xm, 0.0).action(0);
    CHECK((up - um) / (2 * eps) == Approx(plan.gains[0](0, i)).epsilon(1e-6));
  }
  // Converged: a second iteration finds nothing cheaper.
  o.ilqr.iterations = 3;
  const PlanResult more = MakePlanner(o)->Plan(*model, problem, x0, 0.0);
  CHECK(more.expected_cost == Approx(plan.expected_cost).epsilon(1e-10));
}

TEST_CASE("ilqr: the nominal's cost never rises over the iterations", "[ilqr]") {
  const Integrator integrator = GENERATE(Integrator::kEuler, Integrator::kRk4);
  CAPTURE(IntegratorName(integrator));
  const auto model = TruePendulum();
  const ControlProblem problem = PendulumProblem(3.0);
  const Eigen::VectorXd x0 = Eigen::Vector3d(std::cos(0.3), std::sin(0.3), 0.5);
  double previous = std::numeric_limits<double>::infinity();
  double first = 0.0;
  // i iterations from the same start repeat the first i − 1 (deterministic), so the costs of
  // fresh planners with 1, 2, ... iterations are the sequence of one run.
  for (int iterations = 1; iterations <= 12; ++iterations) {
    CAPTURE(iterations);
    const PlanResult r =
        MakePlanner(IlqrOptionsWith(40, iterations, integrator))->Plan(*model, problem, x0, 0.0);
    REQUIRE(std::isfinite(r.expected_cost));
    CHECK(r.expected_cost <= previous);
    if (iterations == 1) first = r.expected_cost;
    previous = r.expected_cost;
  }
  // And it does decrease: zero actions leave the pendulum hanging.
  const PlanResult zero_cost = [&] {
    PlannerOptions o = IlqrOptionsWith(40, 1, integrator);
    o.ilqr.line_search_steps = 1;
    o.ilqr.min_step = 1.0;
    return MakePlanner(o)->Plan(*model, problem, x0, 0.0);
  }();
  Eigen::VectorXd zero_costs;
  RolloutWorkspace ws;
  EvaluateSequences(*model, problem, x0, 0.0,
                    std::vector<Eigen::MatrixXd>(40, Eigen::MatrixXd::Zero(1, 1)), &zero_costs, &ws,
                    integrator);
  CHECK(first < zero_costs(0));
  CHECK(previous < 0.9 * zero_costs(0));
  CHECK(zero_cost.expected_cost <= zero_costs(0));
}

// Swing-up from rest is non-convex: with too short a horizon the nearest KKT point leans on the
// torque limit (every action clamped, gradient outward) and stays there. The study's Euler and
// horizon 30 swing it up from zeros; RK4, without Euler's energy gain, needs a longer horizon and
// sampling's start (measured: H = 35 or 50 with sampling up, H ≤ 30 from zeros not).
struct SwingCase {
  Integrator integrator;
  int horizon;
  IlqrOptions::Init init;
};

TEST_CASE("ilqr: swings the true pendulum up and holds it, every action within the bounds",
          "[ilqr]") {
  const SwingCase c = GENERATE(SwingCase{Integrator::kEuler, 30, IlqrOptions::Init::kZero},
                               SwingCase{Integrator::kEuler, 30, IlqrOptions::Init::kSampling},
                               SwingCase{Integrator::kRk4, 50, IlqrOptions::Init::kSampling});
  CAPTURE(IntegratorName(c.integrator), c.horizon, IlqrInitName(c.init));
  const auto model = TruePendulum();
  // The torque cannot hold the pendulum out against gravity (4 < g): it must swing.
  const ControlProblem problem = PendulumProblem(4.0);
  PlannerOptions o = IlqrOptionsWith(c.horizon, 2, c.integrator);
  o.ilqr.init = c.init;
  o.population = 200;
  auto planner = MakePlanner(o);
  Eigen::VectorXd x = Eigen::Vector3d(1.0, 0.0, 0.0);
  int upright = 0;
  for (int step = 0; step < 300; ++step) {
    const double t = 0.05 * step;
    const PlanResult r = planner->Plan(*model, problem, x, t);
    REQUIRE(r.plan.rows() == c.horizon);
    CHECK(r.plan.maxCoeff() <= 4.0);
    CHECK(r.plan.minCoeff() >= -4.0);
    x = SimulatePendulum(x, r.action(0), 0.05);
    const double off = std::abs(WrapAngle(std::atan2(x(1), x(0)) - M_PI));
    upright = off < 0.1 ? upright + 1 : 0;
  }
  CHECK(upright >= 100);  // the last 5 s upright
}

TEST_CASE("ilqr: tight and asymmetric bounds hold for every planned action", "[ilqr]") {
  const auto model = TruePendulum();
  ControlProblem problem = PendulumProblem(1.0);
  problem.u_low(0) = 0.25;  // zero lies outside: the zero start is clipped to 0.25
  problem.u_high(0) = 1.5;
  auto planner = MakePlanner(IlqrOptionsWith(30, 3, Integrator::kEuler));
  Eigen::VectorXd x = Eigen::Vector3d(1.0, 0.0, 0.0);
  int interior = 0;
  for (int step = 0; step < 40; ++step) {
    const PlanResult r = planner->Plan(*model, problem, x, 0.05 * step);
    CHECK(r.plan.minCoeff() >= 0.25);
    CHECK(r.plan.maxCoeff() <= 1.5);
    for (Eigen::Index k = 0; k < r.plan.rows(); ++k) {
      interior += r.plan(k, 0) > 0.25 && r.plan(k, 0) < 1.5;
      // A clamped action has no feedback: it would leave the box at once.
      if (r.plan(k, 0) == 0.25 || r.plan(k, 0) == 1.5) {
        CHECK(r.gains[static_cast<size_t>(k)].isZero());
      }
    }
    x = SimulatePendulum(x, r.action(0), 0.05);
  }
  CHECK(interior > 0);  // not everything on a bound: the test can see an interior solution
}

TEST_CASE("ilqr: the same seed gives the same bits; sampling's start follows the seed", "[ilqr]") {
  const auto model = TruePendulum();
  const ControlProblem problem = PendulumProblem(4.0);
  PlannerOptions o = IlqrOptionsWith(25, 2, Integrator::kRk4);
  o.ilqr.init = IlqrOptions::Init::kSampling;
  o.population = 64;
  o.seed = 9;
  auto first = MakePlanner(o), second = MakePlanner(o);
  o.seed = 10;
  auto other = MakePlanner(o);
  const Eigen::VectorXd x0 = Eigen::Vector3d(1.0, 0.0, 0.0);
  bool differs = false;
  for (int step = 0; step < 5; ++step) {
    const double t = 0.05 * step;
    const PlanResult a = first->Plan(*model, problem, x0, t);
    const PlanResult b = second->Plan(*model, problem, x0, t);
    const PlanResult c = other->Plan(*model, problem, x0, t);
    CHECK(a.plan == b.plan);
    CHECK(a.states == b.states);
    CHECK(a.expected_cost == b.expected_cost);
    REQUIRE(a.gains.size() == b.gains.size());
    for (size_t k = 0; k < a.gains.size(); ++k) CHECK(a.gains[k] == b.gains[k]);
    differs = differs || c.plan != a.plan;
  }
  CHECK(differs);
}

TEST_CASE("ilqr: the options name the field that is wrong", "[ilqr]") {
  PlannerOptions o = IlqrOptionsWith(10, 2, Integrator::kEuler);
  const auto field = [](const PlannerOptions& p) {
    const Issue i = p.Validate();
    return i ? i->field : std::string();
  };
  PlannerOptions bad = o;
  bad.ilqr.line_search_steps = 0;
  CHECK(field(bad) == "ilqr.line_search_steps");
  bad = o;
  bad.ilqr.iterations = 101;
  CHECK(field(bad) == "ilqr.iterations");
  bad = o;
  bad.ilqr.min_step = 0.0;
  CHECK(field(bad) == "ilqr.min_step");
  bad = o;
  bad.ilqr.regularization.factor = 1.0;
  CHECK(field(bad) == "ilqr.regularization.factor");
  bad = o;
  bad.ilqr.regularization.initial = 1e7;
  CHECK(field(bad) == "ilqr.regularization.initial");
  bad = o;
  bad.ilqr.regularization.min = 0.0;
  CHECK(field(bad) == "ilqr.regularization.min");
  bad = o;
  bad.uncertainty = Uncertainty::kTsInf;
  CHECK(field(bad) == "uncertainty.mode");
  CHECK_THROWS_AS(MakePlanner(bad), FieldError);
  CHECK(std::string(PlannerKindName(PlannerOptions::Kind::kIlqr)) == "ilqr");
}

// ---- every model kind through a session ----

std::vector<Transition> PendulumData(int n, double dt, uint64_t seed) {
  Rng rng(seed);
  std::vector<Transition> out;
  for (int i = 0; i < n; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI), w = rng.Uniform(-3, 3);
    Transition tr;
    tr.x = Eigen::Vector3d(std::cos(th), std::sin(th), w);
    tr.u = Eigen::VectorXd::Constant(1, rng.Uniform(-4, 4));
    tr.x_next = SimulatePendulum(tr.x, tr.u(0), dt);
    tr.t = dt * i;
    out.push_back(std::move(tr));
  }
  return out;
}

struct Case {
  const char* name;
  ModelKind kind;
  DerivativeTarget target;
  bool ensemble;
};

const Case kCases[] = {
    {"sindy forward", ModelKind::kSindy, DerivativeTarget::kForward, false},
    {"sindy discrete", ModelKind::kSindy, DerivativeTarget::kDiscrete, false},
    {"ls midpoint", ModelKind::kLs, DerivativeTarget::kMidpoint, false},
    {"sindy ensemble forward", ModelKind::kSindy, DerivativeTarget::kForward, true},
    {"nn forward", ModelKind::kNn, DerivativeTarget::kForward, false},
};

TEST_CASE("ilqr: every model kind and time kind plans; the states are predict's", "[ilqr]") {
  const Case& c = kCases[GENERATE(range(0, static_cast<int>(std::size(kCases))))];
  const Integrator integrator = GENERATE(Integrator::kEuler, Integrator::kRk4);
  CAPTURE(c.name, IntegratorName(integrator));
  SessionConfig config;
  config.name = c.name;
  config.state_names = {"cos_th", "sin_th", "thdot"};
  config.action_names = {"u"};
  config.dt = 0.05;
  config.u_low = Eigen::VectorXd::Constant(1, -4.0);
  config.u_high = Eigen::VectorXd::Constant(1, 4.0);
  config.angles = {AnglePair{0, 1}};
  config.model.kind = c.kind;
  config.model.derivative = c.target;
  config.model.library.polynomial_degree = 2;
  config.model.stlsq.threshold = 0.02;
  if (c.ensemble) {
    EnsembleOptions e;
    e.n_models = 3;
    e.seed = 7;
    config.model.ensemble = e;
  }
  config.model.nn.hidden = {16, 16};
  config.model.nn.first_steps = 300;
  config.refit.every = 0;
  config.refit.window = 0;
  config.refit.min_samples = 1;
  config.planner = IlqrOptionsWith(20, 2, integrator);
  config.cost = PendulumProblem(4.0).cost;
  REQUIRE_FALSE(config.Validate());
  Session session("i", config, 0.0);
  const std::vector<Transition> data = PendulumData(300, 0.05, 11);
  session.AddTransitions(data, std::vector<bool>(data.size(), true));
  session.Refit();
  ActOptions options;
  options.return_plan = true;
  const Eigen::VectorXd x = Eigen::Vector3d(std::cos(0.4), std::sin(0.4), -0.3);
  for (int step = 0; step < 3; ++step) {
    const ActResult r = session.Act(x, 0.05 * step, options);
    REQUIRE(r.source == "planner");
    REQUIRE(r.plan.rows() == 20);
    REQUIRE(r.states.rows() == 21);
    REQUIRE(r.gains.size() == 20);
    CHECK(r.gains[0].rows() == 1);
    CHECK(r.gains[0].cols() == 3);
    REQUIRE(r.expected_cost);
    CHECK(r.plan.cwiseAbs().maxCoeff() <= 4.0);
    CHECK(r.states == session.Predict(x, r.plan, 0.05 * step));
  }
}

}  // namespace
}  // namespace sindyrl
