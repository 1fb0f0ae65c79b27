// The discrete LQR: a closed-form scalar answer, the Riccati recursion's fixed point on a
// coupled system, refusals (an unstable mode the actions cannot reach, weighted or not; a mode
// on the unit circle), the weight checks, and the angle-pair pitfall on the pendulum's upright.

#include <catch2/catch.hpp>
#include <cmath>

#include "control/linearize.hpp"
#include "control/lqr.hpp"
#include "library/feature_library.hpp"
#include "model/sparse_model.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

// The error a call throws ("" and kInternal when it throws none).
template <typename F>
std::pair<ErrorCode, std::string> Failure(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return {e.code(), e.what()};
  }
  return {ErrorCode::kInternal, ""};
}

Eigen::MatrixXd M(int rows, int cols, std::initializer_list<double> values) {
  Eigen::MatrixXd m(rows, cols);
  auto it = values.begin();
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) m(i, j) = *it++;
  }
  return m;
}

TEST_CASE("lqr: the scalar Riccati equation's closed form", "[lqr]") {
  // p = q + a²p − a²b²p²/(r + b²p) with a = 2, b = q = r = 1: p² − 4p − 1 = 0.
  const LqrResult r = SolveDiscreteLqr(M(1, 1, {2}), M(1, 1, {1}), M(1, 1, {1}), M(1, 1, {1}));
  const double p = 2.0 + std::sqrt(5.0);
  CHECK(r.p(0, 0) == Approx(p).epsilon(1e-14));
  CHECK(r.k(0, 0) == Approx(2.0 * p / (1.0 + p)).epsilon(1e-14));
  CHECK(r.closed_loop_eigenvalues(0).real() == Approx(2.0 - 2.0 * p / (1.0 + p)).epsilon(1e-13));
  CHECK(r.spectral_radius < 1.0);
  CHECK(r.doublings <= 10);
}

TEST_CASE("lqr: the fixed point of the Riccati recursion on a coupled system", "[lqr]") {
  // A discretised double integrator with a destabilising coupling and two actions.
  const Eigen::MatrixXd a = M(3, 3, {1.0, 0.05, 0.0, 0.3, 1.0, 0.05, 0.0, -0.1, 1.02});
  const Eigen::MatrixXd b = M(3, 2, {0.0, 0.0, 0.05, 0.0, 0.01, 0.05});
  const Eigen::MatrixXd q = M(3, 3, {2.0, 0.5, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.1});
  const Eigen::MatrixXd r = M(2, 2, {0.01, 0.002, 0.002, 0.02});
  const LqrResult lqr = SolveDiscreteLqr(a, b, q, r);
  // The plain recursion from P = Q, a fixed (large) number of steps: its rate is the closed
  // loop's ρ² per step, so it is far slower, but it is the definition.
  Eigen::MatrixXd p = q;
  for (int k = 0; k < 20000; ++k) {
    const Eigen::MatrixXd gain = (r + b.transpose() * p * b).ldlt().solve(b.transpose() * p * a);
    p = q + a.transpose() * p * a - a.transpose() * p * b * gain;
    p = 0.5 * (p + p.transpose());
  }
  CHECK(test::MaxScaledDiff(lqr.p, p) <= 1e-9);
  CHECK(lqr.residual <= 1e-12);
  CHECK(lqr.spectral_radius < 1.0);
  const Eigen::MatrixXd closed = a - b * lqr.k;
  Eigen::MatrixXd power = Eigen::MatrixXd::Identity(3, 3);
  for (int k = 0; k < 2000; ++k) power = closed * power;
  CHECK(power.cwiseAbs().maxCoeff() < 1e-6);  // ρ < 1 by counts, not by the eigen solver
  // Sorted by decreasing modulus.
  for (Eigen::Index i = 1; i < lqr.closed_loop_eigenvalues.size(); ++i) {
    CHECK(std::abs(lqr.closed_loop_eigenvalues(i - 1)) >= std::abs(lqr.closed_loop_eigenvalues(i)));
  }
  CHECK(std::abs(lqr.closed_loop_eigenvalues(0)) == lqr.spectral_radius);
}

TEST_CASE("lqr: no stabilizing solution is refused with the reason", "[lqr]") {
  // Mode 0 is unstable (1.1) and the action does not reach it.
  const Eigen::MatrixXd a = M(2, 2, {1.1, 0.0, 0.0, 0.5});
  const Eigen::MatrixXd b = M(2, 1, {0.0, 1.0});
  const Eigen::MatrixXd r = M(1, 1, {1.0});
  SECTION("weighted by Q: P grows without bound") {
    const auto [code, message] = Failure([&] { SolveDiscreteLqr(a, b, M(2, 2, {1, 0, 0, 1}), r); });
    CHECK(code == ErrorCode::kNoSolution);
    CHECK_THAT(message, Catch::Contains("grows without bound"));
  }
  SECTION("not weighted: P converges, the closed loop does not") {
    const auto [code, message] = Failure([&] { SolveDiscreteLqr(a, b, M(2, 2, {0, 0, 0, 1}), r); });
    CHECK(code == ErrorCode::kNoSolution);
    CHECK_THAT(message, Catch::Contains("spectral radius 1.1"));
    CHECK_THAT(message, Catch::Contains("cannot stabilize"));
  }
  SECTION("a weighted mode on the unit circle: the doubling does not settle") {
    const Eigen::MatrixXd on_circle = M(2, 2, {1.0, 0.0, 0.0, 0.5});
    const auto [code, message] = Failure([&] {
      SolveDiscreteLqr(on_circle, b, M(2, 2, {1, 0, 0, 1}), r);
    });
    CHECK(code == ErrorCode::kNoSolution);
    CHECK_THAT(message, Catch::Contains("no stabilizing LQR solution"));
  }
}

TEST_CASE("lqr: an unstable mode Q does not weight still gets the stabilizing gain", "[lqr]") {
  // x' = 1.2·x + u, Q = 0, R = 1: P = 0 solves the Riccati equation but K = 0 does not
  // stabilize; the stabilizing solution is p = (a² − 1)·r = 0.44, K = a·p/(r + p) = 0.36667,
  // and the closed loop a − K = 1/a.
  const LqrResult s =
      SolveDiscreteLqr(M(1, 1, {1.2}), M(1, 1, {1.0}), M(1, 1, {0.0}), M(1, 1, {1.0}));
  CHECK(s.p(0, 0) == Approx(0.44).epsilon(1e-8));
  CHECK(s.k(0, 0) == Approx(1.2 * 0.44 / 1.44).epsilon(1e-8));
  CHECK(s.spectral_radius == Approx(1.0 / 1.2).epsilon(1e-8));
  // The same with a weighted stable mode beside it.
  const LqrResult t = SolveDiscreteLqr(M(2, 2, {1.2, 0.0, 0.0, 0.5}), M(2, 1, {1.0, 0.0}),
                                       M(2, 2, {0.0, 0.0, 0.0, 1.0}), M(1, 1, {1.0}));
  CHECK(t.k(0, 0) == Approx(1.2 * 0.44 / 1.44).epsilon(1e-8));
  CHECK(t.spectral_radius < 1.0);
}

TEST_CASE("lqr: weight matrices must be symmetric, Q semidefinite and R definite", "[lqr]") {
  CHECK_FALSE(CheckWeightMatrix(M(2, 2, {1, 0, 0, 0}), "Q", false));
  CHECK_FALSE(CheckWeightMatrix(M(1, 1, {0.002}), "R", true));
  // Entries near the double range: the eigenvalues are taken of the matrix scaled to 1.
  CHECK_FALSE(CheckWeightMatrix(M(2, 2, {1e308, 1e307, 1e307, 1e308}), "R", true));
  const Issue huge = CheckWeightMatrix(M(2, 2, {1e308, 0, 0, -1e308}), "Q", false);
  REQUIRE(huge);
  CHECK(huge->Sentence() == "Q must be positive semidefinite; its smallest eigenvalue is -1e+308");
  const Issue asym = CheckWeightMatrix(M(2, 2, {1, 1, 2, 1}), "Q", false);
  REQUIRE(asym);
  CHECK(asym->Sentence() == "Q is not symmetric: Q[0][1] = 1 but Q[1][0] = 2");
  const Issue indefinite = CheckWeightMatrix(M(2, 2, {1, 0, 0, -1}), "Q", false);
  REQUIRE(indefinite);
  CHECK(indefinite->Sentence() == "Q must be positive semidefinite; its smallest eigenvalue is -1");
  const Issue singular = CheckWeightMatrix(M(1, 1, {0}), "R", true);
  REQUIRE(singular);
  CHECK(singular->Sentence() == "R must be positive definite; its smallest eigenvalue is 0");
}

// The pendulum's true model (cos θ, sin θ, θ̇) as Θ·Ξᵀ.
std::shared_ptr<const SparseModel> TruePendulum() {
  LibraryOptions options;
  options.polynomial_degree = 2;
  FeatureLibrary library(options, {"c", "s", "w", "u"});
  const std::vector<std::string> names = library.names();
  const auto column = [&](const std::string& name) {
    return static_cast<Eigen::Index>(std::find(names.begin(), names.end(), name) - names.begin());
  };
  FitResult fit;
  fit.coefficients = Eigen::MatrixXd::Zero(3, library.size());
  fit.coefficients(0, column("s w")) = -1.0;
  fit.coefficients(1, column("c w")) = 1.0;
  fit.coefficients(2, column("w")) = -0.1;
  fit.coefficients(2, column("s")) = -9.81;
  fit.coefficients(2, column("u")) = 1.0;
  fit.support = (fit.coefficients.array() != 0.0).matrix();
  fit.rmse = Eigen::VectorXd::Zero(3);
  return std::make_shared<const SparseModel>(ModelKind::kSindy, std::move(library), 3, 1, fit);
}

TEST_CASE("lqr: the pendulum's upright needs the projection of its angle pair", "[lqr]") {
  const auto model = TruePendulum();
  ControlProblem problem;
  problem.dt = 0.05;
  problem.angles = {AnglePair{0, 1}};
  CostTerm angle;
  angle.kind = CostTerm::Kind::kAngle;
  angle.sin_index = 1;
  angle.target = M_PI;
  CostTerm rate;
  rate.index = 2;
  rate.weight = 0.1;
  CostTerm action;
  action.kind = CostTerm::Kind::kAction;
  action.weight = 0.001;
  problem.cost = Cost({angle, rate, action});
  const Eigen::VectorXd x = Eigen::Vector3d(-1.0, 0.0, 0.0), u = Eigen::VectorXd::Zero(1);
  CostDerivatives cost;
  problem.cost.Derivatives(x, u, 0.0, &cost);
  for (Integrator integrator : {Integrator::kEuler, Integrator::kRk4}) {
    CAPTURE(IntegratorName(integrator));
    const StepLinearization step = LinearizeStep(*model, problem, integrator, x, u, 0.0);
    const LqrResult lqr = SolveDiscreteLqr(step.a, step.b, cost.lxx, cost.luu);
    CHECK(lqr.spectral_radius < 1.0);
    CHECK(lqr.p.cwiseAbs().maxCoeff() < 1e3);
    // The radial (cos) direction is gone: eigenvalue 0.
    CHECK(std::abs(lqr.closed_loop_eigenvalues(2)) <= 1e-12);
    // Without the projection the cos direction keeps eigenvalue 1, out of the actions' reach.
    ControlProblem unprojected = problem;
    unprojected.angles.clear();
    const StepLinearization raw = LinearizeStep(*model, unprojected, integrator, x, u, 0.0);
    const auto [code, message] =
        Failure([&] { SolveDiscreteLqr(raw.a, raw.b, cost.lxx, cost.luu); });
    CHECK(code == ErrorCode::kNoSolution);
    CHECK_THAT(message, Catch::Contains("spectral radius 1"));
  }
}

}  // namespace
}  // namespace sindyrl
