// The performance fast paths change no results: WrapAngle's libm-free remainder gives the bits
// std::remainder gives, and two-thread rollouts give the bits one thread gives, for every
// model kind and planner.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/random.hpp"
#include "cost/cost.hpp"
#include "library/feature_library.hpp"
#include "model/nn_model.hpp"
#include "model/sparse_model.hpp"
#include "nn/mlp.hpp"
#include "planner/planner.hpp"
#include "planner/planner_kinds.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

// The definition before the fast path: (−π, π] by std::remainder.
double WrapAngleReference(double a) {
  double w = std::remainder(a, 2.0 * M_PI);
  if (w <= -M_PI) w += 2.0 * M_PI;
  return w;
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool SameBits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
}

TEST_CASE("WrapAngle has the bits of std::remainder everywhere", "[cost][fast]") {
  constexpr double kP = 2.0 * M_PI, kH = M_PI, kInf = std::numeric_limits<double>::infinity();
  std::vector<double> edges = {0.0,      -0.0,      kH,        -kH,        kP,        -kP,
                               1.5 * kP, -1.5 * kP, kP + kH,   -(kP + kH), 2 * kP,    -2 * kP,
                               3 * kH,   -3 * kH,   4 * kP,    1e-300,     -1e-300,   5e-324,
                               -5e-324,  1e300,     -1e300,    kInf,       -kInf,     std::nan(""),
                               0.5 * kH, 2.5 * kH,  -2.5 * kH, 1.75 * kP,  -1.75 * kP};
  // Every edge and its neighbours up to 4 ulps either side.
  std::vector<double> values;
  for (double e : edges) {
    double up = e, down = e;
    values.push_back(e);
    for (int i = 0; i < 4; ++i) {
      up = std::nextafter(up, kInf);
      down = std::nextafter(down, -kInf);
      values.push_back(up);
      values.push_back(down);
    }
  }
  Rng rng(17);
  for (int i = 0; i < 200000; ++i) values.push_back(rng.Uniform(-5 * kP, 5 * kP));
  for (int i = 0; i < 20000; ++i) {
    values.push_back((rng.Uniform() < 0.5 ? -1 : 1) *
                     std::ldexp(rng.Uniform(), static_cast<int>(rng.NextU64() % 80) - 60));
  }
  // What the cost feeds it: atan2 of a point minus a target in [−2π, 2π].
  for (int i = 0; i < 20000; ++i) {
    values.push_back(std::atan2(rng.Normal(), rng.Normal()) - rng.Uniform(-kP, kP));
  }
  size_t mismatches = 0;
  double first = 0.0;
  for (double v : values) {
    if (!SameBits(WrapAngle(v), WrapAngleReference(v)) &&
        !(std::isnan(v) && std::isnan(WrapAngle(v)))) {
      if (mismatches++ == 0) first = v;
    }
  }
  CAPTURE(first, values.size());
  CHECK(mismatches == 0);
  CHECK(WrapAngle(-kH) == kH);
  CHECK(std::isnan(WrapAngle(kInf)));
}

using Names = std::vector<std::string>;

// The library evaluation before the fast path: every term starts from ones.
Eigen::MatrixXd EvaluateReference(const FeatureLibrary& library, const Eigen::MatrixXd& z) {
  Eigen::MatrixXd theta(z.rows(), library.size());
  for (int j = 0; j < library.size(); ++j) {
    auto out = theta.col(j);
    out.setOnes();
    for (const Factor& f : library.terms()[static_cast<size_t>(j)].factors) {
      const auto c = z.col(f.var);
      switch (f.kind) {
        case Factor::Kind::kPower:
          for (int k = 0; k < f.power; ++k) out.array() *= c.array();
          break;
        case Factor::Kind::kSin:
          out.array() *= c.array().sin();
          break;
        case Factor::Kind::kCos:
          out.array() *= c.array().cos();
          break;
      }
    }
  }
  return theta;
}

TEST_CASE("Library evaluation has the bits of the ones-then-multiply form", "[library][fast]") {
  LibraryOptions lib;
  lib.polynomial_degree = 3;
  lib.terms = {"sin(a)", "cos(b) * c", "a * sin(c)", "b^4 * cos(a)", "sin(a) * cos(a) * c^2"};
  const FeatureLibrary library(lib, {"a", "b", "c"});
  Rng rng(12);
  Eigen::MatrixXd z(2003, 3);
  for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = rng.Normal(0.0, 3.0);
  // Values where a multiplication by one could matter, if it ever did.
  const double special[] = {
      0.0,         -0.0, 5e-324, -5e-324, 1e308, -1e308, std::numeric_limits<double>::infinity(),
      std::nan("")};
  for (int k = 0; k < 8; ++k) {
    for (int j = 0; j < 3; ++j) z(k * 3 + j, j) = special[k];
  }
  Eigen::MatrixXd theta;
  library.Evaluate(z, &theta);
  const Eigen::MatrixXd want = EvaluateReference(library, z);
  REQUIRE(theta.rows() == want.rows());
  REQUIRE(theta.cols() == want.cols());
  CHECK(std::memcmp(theta.data(), want.data(), sizeof(double) * static_cast<size_t>(want.size())) ==
        0);
  // And through the (x, u) overload the models use.
  Eigen::MatrixXd theta2;
  library.Evaluate(Eigen::MatrixXd(z.leftCols(2)), Eigen::MatrixXd(z.rightCols(1)), &theta2);
  CHECK(std::memcmp(theta2.data(), want.data(),
                    sizeof(double) * static_cast<size_t>(want.size())) == 0);
}

std::shared_ptr<const SparseModel> Sparse(const LibraryOptions& lib, const Names& vars, int nx,
                                          uint64_t seed) {
  FeatureLibrary library(lib, vars);
  Rng rng(seed);
  FitResult fit;
  fit.coefficients.resize(nx, library.size());
  for (Eigen::Index i = 0; i < fit.coefficients.size(); ++i) {
    // Sparse and small, so most rollouts stay finite; some diverge (cost +∞), which must too.
    fit.coefficients(i) = rng.Uniform() < 0.4 ? rng.Normal(0.0, 0.7) : 0.0;
  }
  fit.support = (fit.coefficients.array() != 0.0).matrix();
  fit.rmse = Eigen::VectorXd::Zero(nx);
  return std::make_shared<const SparseModel>(ModelKind::kSindy, std::move(library), nx,
                                             static_cast<int>(vars.size()) - nx, std::move(fit));
}

ControlProblem Pendulum() {
  ControlProblem p;
  p.dt = 0.05;
  p.u_low = Eigen::VectorXd::Constant(1, -4.0);
  p.u_high = Eigen::VectorXd::Constant(1, 4.0);
  p.angles = {AnglePair{0, 1}};
  CostTerm angle;
  angle.kind = CostTerm::Kind::kAngle;
  angle.index = 0;
  angle.sin_index = 1;
  angle.target = M_PI;
  CostTerm rate;
  rate.kind = CostTerm::Kind::kStateReference;
  rate.index = 2;
  rate.reference.period = 3.0;
  rate.weight = 0.1;
  CostTerm effort;
  effort.kind = CostTerm::Kind::kAction;
  effort.weight = 0.001;
  p.cost = Cost({angle, rate, effort});
  return p;
}

std::vector<Eigen::MatrixXd> Actions(int n, int h, uint64_t seed) {
  Rng rng(seed);
  std::vector<Eigen::MatrixXd> a(static_cast<size_t>(h), Eigen::MatrixXd(n, 1));
  for (auto& m : a) {
    for (Eigen::Index i = 0; i < n; ++i) m(i, 0) = rng.Uniform(-4.0, 4.0);
  }
  return a;
}

struct ThreadsGuard {
  explicit ThreadsGuard(int t) : saved(RolloutThreads()) { SetRolloutThreads(t); }
  ~ThreadsGuard() { SetRolloutThreads(saved); }
  int saved;
};

TEST_CASE("Two-thread rollouts give one thread's bits for every model kind", "[planner][fast]") {
  const Names vars = {"cos_th", "sin_th", "thdot", "u"};
  LibraryOptions poly;
  poly.polynomial_degree = 2;
  LibraryOptions trig;
  trig.polynomial_degree = 1;
  trig.terms = {"sin(thdot)", "cos(thdot) * u", "sin_th * thdot^2"};
  Rng rng(4);
  const Mlp net({4, 32, 32, 3}, WeightInit::kHeUniform, &rng);
  const std::vector<std::pair<std::string, ModelPtr>> models = {
      {"polynomial", Sparse(poly, vars, 3, 1)},
      {"trigonometric", Sparse(trig, vars, 3, 2)},
      {"nn", std::make_shared<const NnModel>(net, 3, 1, NnFitReport{})}};
  const ControlProblem problem = Pendulum();
  const Eigen::VectorXd x0 = Eigen::Vector3d(std::cos(0.3), std::sin(0.3), 0.2);
  for (const auto& [name, model] : models) {
    for (int n : {128, 129, 1000, 1001, 4003}) {
      CAPTURE(name, n);
      const std::vector<Eigen::MatrixXd> actions = Actions(n, 25, static_cast<uint64_t>(n));
      Eigen::VectorXd one, two;
      RolloutWorkspace ws1, ws2;
      {
        ThreadsGuard g(1);
        EvaluateSequences(*model, problem, x0, 0.7, actions, &one, &ws1);
      }
      {
        ThreadsGuard g(2);
        EvaluateSequences(*model, problem, x0, 0.7, actions, &two, &ws2);
        // Twice on the same workspace: reused buffers change nothing either.
        Eigen::VectorXd again;
        EvaluateSequences(*model, problem, x0, 0.7, actions, &again, &ws2);
        CHECK(SameBits(again, one));
      }
      CHECK(SameBits(two, one));
      CHECK(one.allFinite() == two.allFinite());
    }
  }
}

TEST_CASE("Two-thread planners choose what one-thread planners choose", "[planner][fast]") {
  LibraryOptions poly;
  poly.polynomial_degree = 2;
  const auto model = Sparse(poly, {"cos_th", "sin_th", "thdot", "u"}, 3, 9);
  const ControlProblem problem = Pendulum();
  const Eigen::VectorXd x0 = Eigen::Vector3d(1.0, 0.0, 0.0);  // exactly hanging down
  for (auto kind : SamplingPlannerKinds()) {
    PlannerOptions o;
    o.kind = kind;
    o.population = 700;
    o.horizon = 15;
    o.seed = 5;
    CAPTURE(PlannerKindName(kind));
    auto one = MakePlanner(o), two = MakePlanner(o);
    for (int step = 0; step < 3; ++step) {
      PlanResult a, b;
      {
        ThreadsGuard g(1);
        a = one->Plan(*model, problem, x0, 0.05 * step);
      }
      {
        ThreadsGuard g(2);
        b = two->Plan(*model, problem, x0, 0.05 * step);
      }
      CHECK(SameBits(a.plan, b.plan));
      CHECK(SameBits(a.expected_cost, b.expected_cost));
    }
  }
}

TEST_CASE("A failing model fails the two-thread rollout cleanly", "[planner][fast]") {
  // 600 rows in generic chunks of 256: a throw in the first chunk or the last (whichever thread
  // runs it) must reach the caller, not terminate the process.
  struct Broken final : DynamicsModel {
    std::string kind() const override { return "broken"; }
    int state_dim() const override { return 3; }
    int action_dim() const override { return 1; }
    void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double,
                    Eigen::MatrixXd* xdot, ModelScratch*) const override {
      if ((u.array() == 9.0).any()) throw Error(ErrorCode::kInternal, "broken model");
      xdot->setZero(x.rows(), 3);
    }
  };
  ThreadsGuard g(2);
  const Broken model;
  for (Eigen::Index bad : {10, 550}) {
    CAPTURE(bad);
    std::vector<Eigen::MatrixXd> actions = Actions(600, 5, 1);
    actions[2](bad, 0) = 9.0;
    Eigen::VectorXd costs;
    RolloutWorkspace ws;
    CHECK_THROWS_AS(
        EvaluateSequences(model, Pendulum(), Eigen::Vector3d(1, 0, 0), 0.0, actions, &costs, &ws),
        Error);
  }
  Eigen::VectorXd costs;
  RolloutWorkspace ws;
  EvaluateSequences(model, Pendulum(), Eigen::Vector3d(1, 0, 0), 0.0, Actions(600, 5, 1), &costs,
                    &ws);
  CHECK(costs.size() == 600);
}

}  // namespace
}  // namespace sindyrl
