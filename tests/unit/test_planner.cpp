// Planners and rollouts on models with known behaviour, swept over every planner kind.

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "library/feature_library.hpp"
#include "model/sparse_model.hpp"
#include "planner/planner.hpp"
#include "planner/planner_kinds.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;
using test::Str;
constexpr double kInf = std::numeric_limits<double>::infinity();

// ẋ = Θ(x, u)·Ξᵀ with the given library and coefficients, as a fit would build it.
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

LibraryOptions Degree(int d) {
  LibraryOptions lib;
  lib.polynomial_degree = d;
  return lib;
}

// ṗ = v, v̇ = u over the library (1, p, v, u).
std::shared_ptr<const SparseModel> DoubleIntegrator() {
  Eigen::MatrixXd coef(2, 4);
  coef << 0, 0, 1, 0,  //
      0, 0, 0, 1;
  return MakeModel(Degree(1), {"p", "v"}, {"u"}, coef);
}

// ẋ = −x + u over (1, x, u).
std::shared_ptr<const SparseModel> FirstOrder() {
  Eigen::MatrixXd coef(1, 3);
  coef << 0, -1, 1;
  return MakeModel(Degree(1), {"x"}, {"u"}, coef);
}

CostTerm State(int index, double target, double weight) {
  CostTerm t;
  t.kind = CostTerm::Kind::kState;
  t.index = index;
  t.target = target;
  t.weight = weight;
  return t;
}

CostTerm Action(int index, double weight) {
  CostTerm t;
  t.kind = CostTerm::Kind::kAction;
  t.index = index;
  t.weight = weight;
  return t;
}

ControlProblem Problem(double low, double high, std::vector<CostTerm> terms, double dt = 0.05) {
  ControlProblem p;
  p.dt = dt;
  p.u_low = Eigen::VectorXd::Constant(1, low);
  p.u_high = Eigen::VectorXd::Constant(1, high);
  p.cost = Cost(std::move(terms));
  return p;
}

PlannerOptions Options(PlannerOptions::Kind kind, uint64_t seed = 1) {
  PlannerOptions o;
  o.kind = kind;
  o.horizon = 20;
  o.population = kind == PlannerOptions::Kind::kCem ? 100 : 300;
  o.seed = seed;
  return o;
}

// Closed loop on the model itself (Euler steps, as the planner predicts): the states reached,
// one row per step (x0 first).
Eigen::MatrixXd RunClosedLoop(Planner* planner, const DynamicsModel& model,
                              const ControlProblem& problem, Eigen::VectorXd x, int steps) {
  ModelScratch scratch;
  Eigen::MatrixXd xdot, states(steps + 1, x.size());
  states.row(0) = x.transpose();
  for (int k = 0; k < steps; ++k) {
    const double t = k * problem.dt;
    const PlanResult r = planner->Plan(model, problem, x, t);
    REQUIRE(r.action.size() == 1);
    REQUIRE(std::isfinite(r.action(0)));
    model.Derivative(x.transpose(), r.action.transpose(), t, &xdot, &scratch);
    x += problem.dt * xdot.row(0).transpose();
    states.row(k + 1) = x.transpose();
  }
  return states;
}

void CheckWithinBounds(const PlanResult& r, const ControlProblem& p, int horizon) {
  const auto nu = p.u_low.size();
  REQUIRE(r.action.size() == nu);
  REQUIRE(r.plan.rows() == horizon);
  REQUIRE(r.plan.cols() == nu);
  for (Eigen::Index j = 0; j < nu; ++j) {
    CHECK(r.action(j) >= p.u_low(j));
    CHECK(r.action(j) <= p.u_high(j));
    CHECK(r.plan.col(j).minCoeff() >= p.u_low(j));
    CHECK(r.plan.col(j).maxCoeff() <= p.u_high(j));
  }
  CHECK(r.plan.row(0).transpose() == r.action);
}

// The kinds that sample candidates (the table's; iLQR: test_ilqr.cpp).
const std::vector<PlannerOptions::Kind> kKinds = SamplingPlannerKinds();

TEST_CASE("planner: drives a double integrator to its target", "[planner]") {
  const auto kind = GENERATE(from_range(kKinds));
  CAPTURE(PlannerKindName(kind));
  const auto model = DoubleIntegrator();
  const ControlProblem problem =
      Problem(-2.0, 2.0, {State(0, 1.0, 1.0), State(1, 0.0, 0.1), Action(0, 0.001)});
  auto planner = MakePlanner(Options(kind));
  const Eigen::MatrixXd xs =
      RunClosedLoop(planner.get(), *model, problem, Eigen::Vector2d(0, 0), 160);
  // Over the last second (20 steps): at the target and nearly at rest.
  const Eigen::MatrixXd tail = xs.bottomRows(20);
  CAPTURE(Str(tail.transpose()));
  CHECK((tail.col(0).array() - 1.0).abs().maxCoeff() < 0.1);
  CHECK(tail.col(1).cwiseAbs().maxCoeff() < 0.3);
}

TEST_CASE("planner: holds a first-order system at its set point", "[planner]") {
  const auto kind = GENERATE(from_range(kKinds));
  CAPTURE(PlannerKindName(kind));
  const auto model = FirstOrder();
  const ControlProblem problem = Problem(-1.0, 1.0, {State(0, 0.5, 1.0)});
  auto planner = MakePlanner(Options(kind));
  const Eigen::MatrixXd xs =
      RunClosedLoop(planner.get(), *model, problem, Eigen::VectorXd::Constant(1, -0.5), 100);
  // Random shooting's first action is noisy (the best of 300 random sequences says little about
  // its first step): judge the mean error over the last 2 s, against 0.5 for doing nothing. Over
  // seeds 1–12 it is 0.03–0.11 for random shooting (with either generator the planner has had).
  const Eigen::ArrayXd err = xs.col(0).bottomRows(40).array() - 0.5;
  CAPTURE(Str(xs.col(0).bottomRows(40).transpose()));
  const bool cem = kind == PlannerOptions::Kind::kCem;
  CHECK(err.abs().mean() < (cem ? 0.05 : 0.15));
  CHECK(err.abs().maxCoeff() < (cem ? 0.15 : 0.3));
}

TEST_CASE("planner: the same seed gives the same actions", "[planner]") {
  const auto kind = GENERATE(from_range(kKinds));
  CAPTURE(PlannerKindName(kind));
  const auto model = DoubleIntegrator();
  const ControlProblem problem = Problem(-2.0, 2.0, {State(0, 1.0, 1.0), Action(0, 0.01)});
  auto a = MakePlanner(Options(kind, 7));
  auto b = MakePlanner(Options(kind, 7));
  auto c = MakePlanner(Options(kind, 8));
  bool any_different = false;
  for (int k = 0; k < 5; ++k) {
    const Eigen::VectorXd x = Eigen::Vector2d(0.1 * k, -0.2 * k);
    const PlanResult ra = a->Plan(*model, problem, x, 0.05 * k);
    const PlanResult rb = b->Plan(*model, problem, x, 0.05 * k);
    const PlanResult rc = c->Plan(*model, problem, x, 0.05 * k);
    CHECK(ra.action == rb.action);
    CHECK(ra.plan == rb.plan);
    CHECK(ra.expected_cost == rb.expected_cost);
    any_different = any_different || ra.action != rc.action;
  }
  CHECK(any_different);
}

TEST_CASE("planner: Reset forgets the warm start, not the random stream", "[planner]") {
  const auto kind = GENERATE(from_range(kKinds));
  CAPTURE(PlannerKindName(kind));
  const auto model = FirstOrder();
  const ControlProblem problem = Problem(-1.0, 1.0, {State(0, 0.5, 1.0)});
  const Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 0.2);
  auto a = MakePlanner(Options(kind, 3));
  auto fresh = MakePlanner(Options(kind, 3));
  const PlanResult first = a->Plan(*model, problem, x, 0.0);
  a->Reset();
  const PlanResult second = a->Plan(*model, problem, x, 0.0);
  const PlanResult fresh_first = fresh->Plan(*model, problem, x, 0.0);
  CHECK(first.plan == fresh_first.plan);
  CHECK(second.plan != first.plan);
}

TEST_CASE("planner: actions stay within asymmetric bounds", "[planner]") {
  const auto kind = GENERATE(from_range(kKinds));
  CAPTURE(PlannerKindName(kind));
  // Two actions: ṗ = v + u2, v̇ = u1, with targets that push u against its bounds.
  Eigen::MatrixXd coef(2, 5);  // features 1, p, v, u1, u2
  coef << 0, 0, 1, 0, 1,       //
      0, 0, 0, 1, 0;
  const auto model = MakeModel(Degree(1), {"p", "v"}, {"u1", "u2"}, coef);
  ControlProblem problem;
  problem.dt = 0.05;
  problem.u_low = Eigen::Vector2d(-0.5, 0.0);
  problem.u_high = Eigen::Vector2d(2.0, 3.0);
  problem.cost = Cost({State(0, -50.0, 1.0), State(1, 40.0, 1.0)});
  PlannerOptions options = Options(kind);
  options.cem.min_std = 0.0;
  auto planner = MakePlanner(options);
  Eigen::VectorXd x = Eigen::Vector2d(0, 0);
  for (int k = 0; k < 8; ++k) {
    const PlanResult r = planner->Plan(*model, problem, x, 0.05 * k);
    CheckWithinBounds(r, problem, options.horizon);
    x(0) += 0.3;
  }
}

TEST_CASE("planner: a diverging model gives +inf cost, never NaN actions", "[planner]") {
  const auto kind = GENERATE(from_range(kKinds));
  CAPTURE(PlannerKindName(kind));
  PlannerOptions options = Options(kind);

  SECTION("x' = 1e308 x^2") {
    LibraryOptions lib;
    lib.terms = {"x^2"};
    const auto model = MakeModel(lib, {"x"}, {"u"}, Eigen::MatrixXd::Constant(1, 1, 1e308));
    const ControlProblem problem = Problem(-1.0, 1.0, {State(0, 0.0, 1.0), Action(0, 0.1)});
    auto planner = MakePlanner(options);
    for (int k = 0; k < 3; ++k) {
      const PlanResult r = planner->Plan(*model, problem, Eigen::VectorXd::Constant(1, 1.0), 0.0);
      CHECK(r.expected_cost == kInf);
      REQUIRE(r.action.allFinite());
      REQUIRE(r.plan.allFinite());
      CheckWithinBounds(r, problem, options.horizon);
    }
  }
  SECTION("x' = 1e308 x^2 - 1e308 x^4 from x = 2: inf - inf = NaN") {
    LibraryOptions lib;
    lib.terms = {"x^2", "x^4"};
    Eigen::MatrixXd coef(1, 2);
    coef << 1e308, -1e308;
    const auto model = MakeModel(lib, {"x"}, {"u"}, coef);
    const ControlProblem problem = Problem(-1.0, 1.0, {State(0, 0.0, 1.0)});
    auto planner = MakePlanner(options);
    const PlanResult r = planner->Plan(*model, problem, Eigen::VectorXd::Constant(1, 2.0), 0.0);
    CHECK(r.expected_cost == kInf);
    REQUIRE(r.action.allFinite());
    CheckWithinBounds(r, problem, options.horizon);
  }
  SECTION("an angle pair overflowing to (inf, inf): its projection is NaN") {
    // With u in [3, 4] both derivatives overflow in the first step.
    LibraryOptions lib;
    lib.terms = {"c^2 * u^2", "s^2 * u^2"};
    Eigen::MatrixXd coef(2, 2);
    coef << 1e308, 0, 0, 1e308;
    const auto model = MakeModel(lib, {"c", "s"}, {"u"}, coef);
    ControlProblem problem = Problem(3.0, 4.0, {});
    CostTerm angle;
    angle.kind = CostTerm::Kind::kAngle;
    angle.index = 0;
    angle.sin_index = 1;
    angle.target = M_PI;
    problem.cost = Cost({angle, Action(0, 0.001)});
    problem.angles = {AnglePair{0, 1}};
    auto planner = MakePlanner(options);
    const PlanResult r = planner->Plan(*model, problem, Eigen::Vector2d(0.8, 0.6), 0.0);
    CHECK(r.expected_cost == kInf);
    REQUIRE(r.action.allFinite());
    CheckWithinBounds(r, problem, options.horizon);
  }
}

TEST_CASE("EvaluateSequences: diverged rollouts cost +inf, finite ones their cost",
          "[planner][rollout]") {
  // ẋ = 1e308·x²·u: zero action stays put, any positive action blows up.
  LibraryOptions lib;
  lib.terms = {"x^2 * u"};
  const auto model = MakeModel(lib, {"x"}, {"u"}, Eigen::MatrixXd::Constant(1, 1, 1e308));
  const ControlProblem problem = Problem(0.0, 1.0, {State(0, 0.0, 1.0)});
  const int horizon = 6;
  std::vector<Eigen::MatrixXd> actions(horizon, Eigen::MatrixXd(3, 1));
  for (auto& a : actions) a << 0.0, 1.0, 0.5;
  Eigen::VectorXd costs;
  RolloutWorkspace ws;
  EvaluateSequences(*model, problem, Eigen::VectorXd::Constant(1, 1.0), 0.0, actions, &costs, &ws);
  REQUIRE(costs.size() == 3);
  CHECK(costs(0) == Approx(horizon * 1.0));  // x stays 1: ℓ = 1 per step
  CHECK(costs(1) == kInf);
  CHECK(costs(2) == kInf);
}

TEST_CASE("ProjectAngles puts each (cos, sin) pair on the unit circle", "[planner]") {
  Eigen::MatrixXd x(3, 5);
  x << 3, 4, 7, 0.1, 0.0,     //
      -0.5, 0, 1, 0.0, -2.0,  //
      0.6, 0.8, -1, 5.0, 12.0;
  ProjectAngles({AnglePair{0, 1}, AnglePair{4, 3}}, &x);
  Eigen::MatrixXd want(3, 5);
  want << 0.6, 0.8, 7, 1.0, 0.0,  //
      -1.0, 0.0, 1, 0.0, -1.0,    //
      0.6, 0.8, -1, 5.0 / 13.0, 12.0 / 13.0;
  CHECK((x - want).cwiseAbs().maxCoeff() < 1e-15);
  ProjectAngles({}, &x);
  CHECK((x - want).cwiseAbs().maxCoeff() < 1e-15);
}

TEST_CASE("Rollout: Euler steps from x0, the cost EvaluateSequences gives", "[planner][rollout]") {
  const auto model = DoubleIntegrator();
  CostTerm ref;
  ref.kind = CostTerm::Kind::kStateReference;
  ref.index = 0;
  ref.reference = SineReference{1.0, 2.0, 0.0, 0.0};
  ref.weight = 1.0;
  const ControlProblem problem =
      Problem(-1.0, 1.0, {ref, State(1, 0.0, 0.1), Action(0, 0.01)}, 0.1);
  const int h = 10;
  const double t0 = 0.35;
  const Eigen::VectorXd x0 = Eigen::Vector2d(0.0, 0.0);

  // Constant u = 1 from rest: v_k = k·dt, p_k = dt²·k(k − 1)/2 (explicit Euler).
  const Eigen::MatrixXd ones = Eigen::MatrixXd::Ones(h, 1);
  const Eigen::MatrixXd states = Rollout(*model, problem, x0, t0, ones);
  REQUIRE(states.rows() == h + 1);
  REQUIRE(states.cols() == 2);
  CHECK(states.row(0) == x0.transpose());
  for (int k = 0; k <= h; ++k) {
    CAPTURE(k);
    CHECK(states(k, 1) == Approx(k * 0.1).margin(1e-14));
    CHECK(states(k, 0) == Approx(0.01 * k * (k - 1) / 2.0).margin(1e-14));
  }

  // Three different sequences: each cost is Σ_k ℓ(x_k, u_k, t0 + k·dt) over its own rollout.
  std::vector<Eigen::MatrixXd> actions(h, Eigen::MatrixXd(3, 1));
  Eigen::MatrixXd seq(h, 3);
  for (int k = 0; k < h; ++k) {
    seq.row(k) << 1.0, -0.5 + 0.1 * k, std::sin(k);
    actions[k] = seq.row(k).transpose();
  }
  Eigen::VectorXd costs;
  RolloutWorkspace ws;
  EvaluateSequences(*model, problem, x0, t0, actions, &costs, &ws);
  REQUIRE(costs.size() == 3);
  for (int i = 0; i < 3; ++i) {
    const Eigen::MatrixXd u = seq.col(i);
    const Eigen::MatrixXd xs = Rollout(*model, problem, x0, t0, u);
    double want = 0.0;
    for (int k = 0; k < h; ++k)
      want += problem.cost.Evaluate(xs.row(k).transpose(), u.row(k).transpose(), t0 + k * 0.1);
    CAPTURE(i);
    CHECK(costs(i) == Approx(want).epsilon(1e-12));
  }
}

TEST_CASE("Rollout keeps angle pairs on the unit circle", "[planner][rollout]") {
  // ċ = −s·w, ṡ = c·w, ẇ = u: Euler alone would spiral outwards.
  Eigen::MatrixXd coef = Eigen::MatrixXd::Zero(3, 15);
  FeatureLibrary lib(Degree(2), {"c", "s", "w", "u"});
  const Names names = lib.names();
  auto col = [&](const std::string& n) {
    return std::find(names.begin(), names.end(), n) - names.begin();
  };
  coef(0, col("s w")) = -1.0;
  coef(1, col("c w")) = 1.0;
  coef(2, col("u")) = 1.0;
  const auto model = MakeModel(Degree(2), {"c", "s", "w"}, {"u"}, coef);
  ControlProblem problem = Problem(-4.0, 4.0, {Action(0, 1.0)});
  problem.angles = {AnglePair{0, 1}};
  const Eigen::MatrixXd xs =
      Rollout(*model, problem, Eigen::Vector3d(1.0, 0.0, 3.0), 0.0, Eigen::MatrixXd::Ones(30, 1));
  REQUIRE(xs.rows() == 31);
  for (int k = 1; k <= 30; ++k) {
    CAPTURE(k);
    CHECK(std::hypot(xs(k, 0), xs(k, 1)) == Approx(1.0).epsilon(1e-12));
  }
  CHECK(xs(30, 2) == Approx(3.0 + 30 * 0.05));
}

TEST_CASE("planner: expected_cost is the cost of the returned plan", "[planner]") {
  const auto kind = GENERATE(from_range(kKinds));
  CAPTURE(PlannerKindName(kind));
  const auto model = DoubleIntegrator();
  const ControlProblem problem =
      Problem(-2.0, 2.0, {State(0, 1.0, 1.0), State(1, 0.0, 0.1), Action(0, 0.001)});
  PlannerOptions options = Options(kind, 5);
  auto planner = MakePlanner(options);
  const Eigen::VectorXd x0 = Eigen::Vector2d(0.3, -0.2);
  const PlanResult r = planner->Plan(*model, problem, x0, 1.0);
  CheckWithinBounds(r, problem, options.horizon);
  std::vector<Eigen::MatrixXd> actions;
  for (int k = 0; k < options.horizon; ++k) actions.push_back(r.plan.row(k));
  Eigen::VectorXd costs;
  RolloutWorkspace ws;
  EvaluateSequences(*model, problem, x0, 1.0, actions, &costs, &ws);
  REQUIRE(costs.size() == 1);
  CHECK(r.expected_cost == Approx(costs(0)).epsilon(1e-9));
  // Doing nothing costs more than the plan.
  std::vector<Eigen::MatrixXd> zeros(options.horizon, Eigen::MatrixXd::Zero(1, 1));
  EvaluateSequences(*model, problem, x0, 1.0, zeros, &costs, &ws);
  CHECK(r.expected_cost < costs(0));
}

TEST_CASE("SparseModel: derivative is theta * Xi^T", "[model]") {
  LibraryOptions lib = Degree(2);
  lib.terms = {"sin(x)"};
  Eigen::MatrixXd coef(1, 7);  // 1, x, u, x^2, x u, u^2, sin(x)
  coef << 0.5, -1.0, 2.0, 0.25, -0.125, 0.0, 3.0;
  const auto model = MakeModel(lib, {"x"}, {"u"}, coef);
  CHECK(model->kind() == "sindy");
  CHECK(model->state_dim() == 1);
  CHECK(model->action_dim() == 1);
  CHECK(model->coefficients() == coef);
  Eigen::MatrixXd x(3, 1), u(3, 1), xdot;
  x << 0.3, -1.2, 2.0;
  u << 1.0, 0.0, -0.7;
  ModelScratch scratch;
  model->Derivative(x, u, 0.0, &xdot, &scratch);
  REQUIRE(xdot.rows() == 3);
  REQUIRE(xdot.cols() == 1);
  for (int i = 0; i < 3; ++i) {
    const double a = x(i), b = u(i);
    const double want = 0.5 - a + 2 * b + 0.25 * a * a - 0.125 * a * b + 3 * std::sin(a);
    CHECK(xdot(i, 0) == Approx(want).epsilon(1e-14));
  }
}

TEST_CASE("PlannerOptions: defaults, names, validation", "[planner]") {
  CHECK(std::string(PlannerKindName(PlannerOptions::Kind::kRandomShooting)) == "random_shooting");
  CHECK(std::string(PlannerKindName(PlannerOptions::Kind::kCem)) == "cem");
  const PlannerOptions d;
  CHECK_FALSE(d.Validate());
  CHECK(d.horizon == 30);
  CHECK(d.population == 500);
  auto message = [](auto mutate) {
    PlannerOptions o;
    mutate(o);
    const Issue issue = o.Validate();
    return issue ? issue->Sentence() : std::string();
  };
  CHECK(message([](PlannerOptions& o) { o.horizon = 0; }).find("horizon") != std::string::npos);
  CHECK(message([](PlannerOptions& o) { o.population = 0; }).find("population") !=
        std::string::npos);
  CHECK(message([](PlannerOptions& o) {
          o.kind = PlannerOptions::Kind::kCem;
          o.cem.iterations = 0;
        }).find("iterations") != std::string::npos);
  CHECK(message([](PlannerOptions& o) {
          o.kind = PlannerOptions::Kind::kCem;
          o.cem.alpha = -0.5;
        }).find("alpha") != std::string::npos);
  CHECK(message([](PlannerOptions& o) {
          o.kind = PlannerOptions::Kind::kCem;
          o.cem.init_std = -1.0;
        }).find("init_std") != std::string::npos);
}

}  // namespace
}  // namespace sindyrl
