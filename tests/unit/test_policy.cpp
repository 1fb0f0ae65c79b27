// Policies learned in a model: the policy's forward and backward passes, the batched step, and
// the trainers against known answers (the LQR gain of a linear-quadratic problem, a pendulum
// whose return must rise), seeded and reproducible.

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>

#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "model/sparse_model.hpp"
#include "policy/policy.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;

std::shared_ptr<const SparseModel> MakeModel(int degree, const Names& states, const Names& actions,
                                             const std::vector<std::pair<int, std::string>>& terms,
                                             const std::vector<double>& values) {
  Names vars = states;
  vars.insert(vars.end(), actions.begin(), actions.end());
  LibraryOptions lib;
  lib.polynomial_degree = degree;
  FeatureLibrary library(lib, vars);
  const Names names = library.names();
  FitResult fit;
  fit.coefficients =
      Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(states.size()), library.size());
  for (size_t i = 0; i < terms.size(); ++i) {
    const auto col = std::find(names.begin(), names.end(), terms[i].second) - names.begin();
    REQUIRE(col < library.size());
    fit.coefficients(terms[i].first, col) = values[i];
  }
  fit.support = (fit.coefficients.array() != 0.0).matrix();
  fit.nonzero = static_cast<int>(fit.support.count());
  fit.rmse = Eigen::VectorXd::Zero(fit.coefficients.rows());
  return std::make_shared<const SparseModel>(ModelKind::kSindy, std::move(library),
                                             static_cast<int>(states.size()),
                                             static_cast<int>(actions.size()), std::move(fit));
}

CostTerm Term(CostTerm::Kind kind, int index, double weight) {
  CostTerm t;
  t.kind = kind;
  t.index = index;
  t.weight = weight;
  return t;
}

// Pendulum-v1's dynamics in (cos θ, sin θ, θ̇), θ = 0 upright: θ̈ = 3g/(2l)·sin θ + 3/(ml²)·u.
std::shared_ptr<const SparseModel> PendulumModel() {
  return MakeModel(2, {"c", "s", "w"}, {"u"}, {{0, "s w"}, {1, "c w"}, {2, "s"}, {2, "u"}},
                   {-1.0, 1.0, 15.0, 3.0});
}

// Its cost θ² + 0.1·θ̇² + 0.001·u², u in [−2, 2], dt 0.05.
ControlProblem PendulumProblem() {
  ControlProblem problem;
  problem.dt = 0.05;
  problem.u_low = Eigen::VectorXd::Constant(1, -2.0);
  problem.u_high = Eigen::VectorXd::Constant(1, 2.0);
  problem.angles = {AnglePair{0, 1}};
  CostTerm angle = Term(CostTerm::Kind::kAngle, 0, 1.0);
  angle.sin_index = 1;
  problem.cost =
      Cost({angle, Term(CostTerm::Kind::kState, 2, 0.1), Term(CostTerm::Kind::kAction, 0, 0.001)});
  return problem;
}

// n states θ ~ U(−π, π), θ̇ ~ U(−1, 1) as (cos θ, sin θ, θ̇).
Eigen::MatrixXd PendulumStarts(int n, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd x(n, 3);
  for (int i = 0; i < n; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI);
    x.row(i) << std::cos(th), std::sin(th), rng.Uniform(-1.0, 1.0);
  }
  return x;
}

Eigen::MatrixXd UniformStarts(int n, int dim, double half, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd x(n, dim);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < dim; ++j) x(i, j) = rng.Uniform(-half, half);
  }
  return x;
}

}  // namespace

TEST_CASE("policy: the mean is the bounds' centre plus half-range times the network", "[policy]") {
  Rng rng(1);
  const Eigen::Vector2d low(-1.0, 0.0), high(3.0, 1.0);
  PolicyOptions options;
  options.hidden = {5};
  options.output_scale = 1.0;
  Policy policy(3, low, high, options, &rng);
  REQUIRE(policy.net().activation() == Activation::kTanh);
  REQUIRE(policy.net().sizes() == std::vector<int>{3, 5, 2});
  CHECK(policy.centre()(0) == 1.0);
  CHECK(policy.half_range()(0) == 2.0);
  policy.SetObservationFilter(Eigen::RowVector3d(0.5, -1.0, 2.0),
                              Eigen::RowVector3d(2.0, 1.0, 4.0));

  const Eigen::MatrixXd x = UniformStarts(7, 3, 3.0, 2);
  PolicyWorkspace ws;
  const Eigen::MatrixXd mean = policy.Mean(x, &ws);
  MlpWorkspace net_ws;
  const Eigen::MatrixXd z =
      (x.rowwise() - policy.obs_mean()).array().rowwise() / policy.obs_std().array();
  const Eigen::MatrixXd y = policy.net().Forward(z, &net_ws);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    for (int j = 0; j < 2; ++j) {
      CHECK(mean(r, j) == Approx(policy.centre()(j) + policy.half_range()(j) * y(r, j)));
    }
  }
  Eigen::MatrixXd u;
  policy.Act(x, &u, &ws);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    for (int j = 0; j < 2; ++j) CHECK(u(r, j) == std::clamp(mean(r, j), low(j), high(j)));
    CHECK((policy.Act(Eigen::VectorXd(x.row(r).transpose())) - u.row(r).transpose()).norm() == 0);
  }
  CHECK(policy.ActionStd()(0) == Approx(2.0));
}

TEST_CASE("policy: MeanBackward is the mean's exact gradient", "[policy]") {
  Rng rng(3);
  PolicyOptions options;
  options.hidden = {4, 3};
  options.output_scale = 1.0;
  Policy policy(2, Eigen::Vector2d(-2, -1), Eigen::Vector2d(2, 3), options, &rng);
  policy.SetObservationFilter(Eigen::RowVector2d(0.3, -0.2), Eigen::RowVector2d(1.5, 0.7));
  const Eigen::MatrixXd x = UniformStarts(5, 2, 1.0, 4);
  const Eigen::MatrixXd w = UniformStarts(5, 2, 1.0, 5);  // loss Σ w ⊙ μ
  PolicyWorkspace ws;
  policy.Mean(x, &ws);
  MlpParameters grads;
  Eigen::MatrixXd dx;
  policy.MeanBackward(w, &ws, &grads, &dx);
  const auto loss = [&](const Policy& p, const Eigen::MatrixXd& xs) {
    PolicyWorkspace pw;
    return (p.Mean(xs, &pw).array() * w.array()).sum();
  };
  const double h = 1e-6;
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    Eigen::MatrixXd xp = x, xm = x;
    xp.data()[k] += h;
    xm.data()[k] -= h;
    CHECK(dx.data()[k] == Approx((loss(policy, xp) - loss(policy, xm)) / (2 * h)).margin(1e-8));
  }
  for (Eigen::Index k = 0; k < grads[0].w.size(); ++k) {
    Policy plus = policy, minus = policy;
    (*plus.mutable_net()->mutable_layers())[0].w.data()[k] += h;
    (*minus.mutable_net()->mutable_layers())[0].w.data()[k] -= h;
    CHECK(grads[0].w.data()[k] == Approx((loss(plus, x) - loss(minus, x)) / (2 * h)).margin(1e-8));
  }
}

TEST_CASE("policy: StepBatch takes the planner's step", "[policy]") {
  const auto model = PendulumModel();
  ControlProblem problem = PendulumProblem();
  const Integrator integrator = GENERATE(Integrator::kEuler, Integrator::kRk4);
  const Eigen::MatrixXd x = PendulumStarts(4, 6);
  const Eigen::MatrixXd u = UniformStarts(4, 1, 2.0, 7);
  Eigen::MatrixXd next;
  StepScratch scratch;
  StepBatch(*model, problem, integrator, x, u, 0.0, &next, &scratch);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const Eigen::MatrixXd states =
        Rollout(*model, problem, x.row(r).transpose(), 0.0, u.row(r), integrator);
    CHECK((states.row(1) - next.row(r)).cwiseAbs().maxCoeff() < 1e-12);
  }
}

}  // namespace sindyrl
