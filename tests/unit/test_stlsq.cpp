// STLSQ against PySINDy (tests/reference/stlsq_cases.json, written by make_fixtures.py), the
// pendulum's known coefficients, and ridge least squares against its closed form.

#include <catch2/catch.hpp>
#include <cmath>

#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "optimizer/stlsq.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;
using test::MaxScaledDiff;
using test::Str;
using test::ToMatrix;

constexpr double kFixtureTol = 1e-9;

struct Problem {
  FeatureLibrary library;
  Eigen::MatrixXd theta, ydot;
};

// Θ from the library and ẋ by forward difference, as the session builds them.
Problem FromFixture(const nlohmann::json& c) {
  Names vars = c["state_names"].get<Names>();
  for (const auto& a : c["action_names"]) vars.push_back(a.get<std::string>());
  LibraryOptions lib;
  lib.polynomial_degree = c["library"]["polynomial_degree"].get<int>();
  lib.include_bias = c["library"]["include_bias"].get<bool>();
  Problem p{FeatureLibrary(lib, vars), {}, {}};
  nlohmann::json xs = nlohmann::json::array(), us = xs, xn = xs;
  for (const auto& t : c["transitions"]) {
    xs.push_back(t["x"]);
    us.push_back(t["u"]);
    xn.push_back(t["x_next"]);
  }
  const Eigen::MatrixXd x = ToMatrix(xs), u = ToMatrix(us), x_next = ToMatrix(xn);
  p.library.Evaluate(x, u, &p.theta);
  p.ydot = (x_next - x) / c["dt"].get<double>();
  return p;
}

StlsqOptions OptionsFromFixture(const nlohmann::json& o) {
  StlsqOptions options;
  options.threshold = o["threshold"];
  options.alpha = o["alpha"];
  options.max_iter = o["max_iter"];
  options.normalize_columns = o["normalize_columns"];
  options.unbias = o["unbias"];
  return options;
}

Eigen::VectorXd Rmse(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y,
                     const Eigen::MatrixXd& coef) {
  const Eigen::MatrixXd r = y - theta * coef.transpose();
  return (r.array().square().colwise().sum() / static_cast<double>(r.rows())).sqrt().transpose();
}

// Plain least squares of y on the given columns (full column rank assumed).
Eigen::VectorXd LeastSquaresOn(const Eigen::MatrixXd& theta, const Eigen::VectorXd& y,
                               const std::vector<int>& cols, double alpha = 0.0) {
  Eigen::MatrixXd xs(theta.rows(), static_cast<Eigen::Index>(cols.size()));
  for (size_t j = 0; j < cols.size(); ++j)
    xs.col(static_cast<Eigen::Index>(j)) = theta.col(cols[j]);
  Eigen::MatrixXd a = xs.transpose() * xs;
  a.diagonal().array() += alpha;
  return a.ldlt().solve(xs.transpose() * y);
}

std::vector<int> SupportOf(const Eigen::RowVectorXd& row) {
  std::vector<int> cols;
  for (Eigen::Index j = 0; j < row.size(); ++j)
    if (row(j) != 0.0) cols.push_back(static_cast<int>(j));
  return cols;
}

TEST_CASE("STLSQ matches PySINDy on every fixture", "[stlsq][reference]") {
  const auto fixture = test::LoadFixture("stlsq_cases.json");
  REQUIRE(fixture["cases"].size() >= 10);
  for (const auto& c : fixture["cases"]) {
    const std::string name = c["name"];
    SECTION(name) {
      const auto& expected = c["expected"];
      Problem p = FromFixture(c);
      REQUIRE(p.library.names() == expected["features"].get<Names>());
      const StlsqOptions options = OptionsFromFixture(c["optimizer"]);
      REQUIRE_FALSE(options.Validate());

      const FitResult fit = FitStlsq(p.theta, p.ydot, options);
      const Eigen::MatrixXd want = ToMatrix(expected["coefficients"]);
      CAPTURE(name, Str(fit.coefficients), Str(want));
      REQUIRE(fit.coefficients.rows() == want.rows());
      REQUIRE(fit.coefficients.cols() == want.cols());
      CHECK(MaxScaledDiff(fit.coefficients, want) <= kFixtureTol);
      // Zeros are exact: a pruned term is 0, not merely small.
      CHECK((fit.coefficients.array() == 0.0).matrix() == (want.array() == 0.0).matrix());

      CHECK(FormatEquations(fit.coefficients, p.library.names(), c["state_names"].get<Names>()) ==
            expected["equations"].get<Names>());

      REQUIRE(fit.support.rows() == want.rows());
      REQUIRE(fit.support.cols() == want.cols());
      CHECK(fit.support == (want.array() != 0.0).matrix());
      CHECK(fit.nonzero == expected["nonzero"].get<int>());
      CHECK(fit.samples == expected["samples"].get<int>());
      CHECK(fit.iterations == expected["iterations"].get<int>());
      REQUIRE(fit.rmse.size() == want.rows());
      CHECK(MaxScaledDiff(fit.rmse, test::ToVector(expected["rmse"])) <= kFixtureTol);
      CHECK(fit.seconds >= 0.0);
    }
  }
}

// θ̈ = −b·θ̇ − g·sin θ + u observed as (cos θ, sin θ, θ̇), RK4 at the benchmark's dt.
struct PendulumData {
  Eigen::MatrixXd x, u, xdot;
};

PendulumData CleanPendulum(int episodes, int steps) {
  constexpr double g = 9.81, b = 0.1, dt = 0.05;
  auto f = [&](const Eigen::Vector2d& s, double u) {
    return Eigen::Vector2d(s(1), -b * s(1) - g * std::sin(s(0)) + u);
  };
  Rng rng(2024);
  PendulumData d;
  d.x.resize(episodes * steps, 3);
  d.u.resize(episodes * steps, 1);
  d.xdot.resize(episodes * steps, 3);
  int row = 0;
  for (int e = 0; e < episodes; ++e) {
    Eigen::Vector2d s(rng.Uniform(-M_PI, M_PI), rng.Uniform(-2.0, 2.0));
    for (int k = 0; k < steps; ++k, ++row) {
      const double u = rng.Uniform(-4.0, 4.0);
      const double th = s(0), w = s(1);
      d.x.row(row) << std::cos(th), std::sin(th), w;
      d.u(row, 0) = u;
      // The exact derivative at the sample: forward differences of RK4 data are biased by
      // O(dt) (at dt = 0.05 the thdot term is off by g·cos θ·dt/2 ≈ 0.25, more than b itself),
      // which would test the finite difference rather than STLSQ.
      d.xdot.row(row) << -std::sin(th) * w, std::cos(th) * w, -b * w - g * std::sin(th) + u;
      const double h = dt / 4;
      for (int i = 0; i < 4; ++i) {
        const Eigen::Vector2d k1 = f(s, u), k2 = f(s + 0.5 * h * k1, u),
                              k3 = f(s + 0.5 * h * k2, u), k4 = f(s + h * k3, u);
        s += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      }
    }
  }
  return d;
}

TEST_CASE("STLSQ recovers the pendulum: g = 9.81, b = 0.1", "[stlsq]") {
  const PendulumData d = CleanPendulum(4, 100);
  LibraryOptions lib;
  lib.polynomial_degree = 2;
  FeatureLibrary library(lib, {"cos_th", "sin_th", "thdot", "u"});
  Eigen::MatrixXd theta;
  library.Evaluate(d.x, d.u, &theta);
  StlsqOptions options;
  options.threshold = 0.05;
  options.alpha = 1e-4;
  const FitResult fit = FitStlsq(theta, d.xdot, options);
  const Names names = library.names();
  auto col = [&](const std::string& n) {
    return static_cast<Eigen::Index>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  CAPTURE(Str(fit.coefficients));
  const Eigen::MatrixXd& c = fit.coefficients;
  CHECK(c(2, col("sin_th")) == Approx(-9.81).epsilon(0.01));
  CHECK(c(2, col("thdot")) == Approx(-0.1).epsilon(0.01));
  CHECK(c(2, col("u")) == Approx(1.0).epsilon(0.01));
  CHECK(c(0, col("sin_th thdot")) == Approx(-1.0).epsilon(0.01));
  CHECK(c(1, col("cos_th thdot")) == Approx(1.0).epsilon(0.01));
  CHECK(fit.nonzero == 5);
  CHECK(fit.samples == 400);
  CHECK(fit.rmse.maxCoeff() < 1e-6);
  // The API's example equations, character for character.
  CHECK(FormatEquations(c, names, {"cos_th", "sin_th", "thdot"}) ==
        Names{"(cos_th)' = -1.000 sin_th thdot", "(sin_th)' =  1.000 cos_th thdot",
              "(thdot)' = -9.810 sin_th + -0.100 thdot +  1.000 u"});
}

// y = Θ·w + noise with a known sparse w, for the option tests below.
struct Synthetic {
  Eigen::MatrixXd theta, y;
};

Synthetic MakeSynthetic(uint64_t seed) {
  Rng rng(seed);
  Synthetic s;
  s.theta.resize(120, 6);
  for (Eigen::Index i = 0; i < s.theta.size(); ++i) s.theta(i) = rng.Normal();
  Eigen::MatrixXd w(6, 2);
  w.col(0) << 2.0, 0.0, -1.5, 0.0, 0.0, 0.8;
  w.col(1) << 0.0, 0.0, 0.0, 0.0, 0.0, 0.0;  // pure noise: must be pruned to a zero row
  s.y = s.theta * w;
  for (Eigen::Index i = 0; i < s.y.size(); ++i) s.y(i) += 0.01 * rng.Normal();
  return s;
}

TEST_CASE("STLSQ: unbias off keeps the ridge solution, on refits plain least squares", "[stlsq]") {
  const Synthetic s = MakeSynthetic(5);
  StlsqOptions options;
  options.threshold = 0.3;
  options.alpha = 20.0;  // strong shrinkage, so the two differ visibly
  options.unbias = false;
  const FitResult ridge = FitStlsq(s.theta, s.y, options);
  options.unbias = true;
  const FitResult unbiased = FitStlsq(s.theta, s.y, options);

  const std::vector<int> support{0, 2, 5};
  REQUIRE(SupportOf(ridge.coefficients.row(0)) == support);
  REQUIRE(SupportOf(unbiased.coefficients.row(0)) == support);
  REQUIRE(ridge.support.rows() == 2);
  REQUIRE(ridge.support.cols() == 6);
  CHECK(ridge.support == unbiased.support);
  // Target 1 is noise: all of it pruned, a zero row either way.
  CHECK(ridge.coefficients.row(1).isZero(0.0));
  CHECK(unbiased.coefficients.row(1).isZero(0.0));
  CHECK(FormatEquation(unbiased.coefficients.row(1), Names{"a", "b", "c", "d", "e", "f"}) ==
        " 0.000");

  const Eigen::VectorXd want_ridge = LeastSquaresOn(s.theta, s.y.col(0), support, 20.0);
  const Eigen::VectorXd want_ls = LeastSquaresOn(s.theta, s.y.col(0), support);
  for (size_t j = 0; j < support.size(); ++j) {
    const auto jj = static_cast<Eigen::Index>(j);
    CHECK(ridge.coefficients(0, support[j]) == Approx(want_ridge(jj)).epsilon(1e-10));
    CHECK(unbiased.coefficients(0, support[j]) == Approx(want_ls(jj)).epsilon(1e-10));
  }
  // Ridge shrinks: every kept coefficient is smaller in magnitude than its unbiased value.
  for (int j : support) {
    CHECK(std::abs(ridge.coefficients(0, j)) < std::abs(unbiased.coefficients(0, j)));
  }
  CHECK(unbiased.coefficients(0, 0) == Approx(2.0).epsilon(0.01));
  CHECK(unbiased.coefficients(0, 2) == Approx(-1.5).epsilon(0.01));
  CHECK(unbiased.coefficients(0, 5) == Approx(0.8).epsilon(0.01));
}

TEST_CASE("STLSQ: a threshold above every weight gives zero rows", "[stlsq]") {
  const Synthetic s = MakeSynthetic(6);
  StlsqOptions options;
  options.threshold = 1e6;
  for (bool unbias : {true, false}) {
    options.unbias = unbias;
    const FitResult fit = FitStlsq(s.theta, s.y, options);
    CHECK(fit.coefficients.rows() == 2);
    CHECK(fit.coefficients.cols() == 6);
    CHECK(fit.coefficients.isZero(0.0));
    CHECK(fit.nonzero == 0);
    CHECK_FALSE(fit.support.any());
    CHECK(fit.iterations >= 1);
    // Nothing predicted: the rmse is that of y itself.
    CHECK(MaxScaledDiff(fit.rmse, Rmse(s.theta, s.y, fit.coefficients)) < 1e-12);
  }
}

TEST_CASE("STLSQ: normalize_columns is invariant to the scale of a column", "[stlsq]") {
  const auto fixture = test::LoadFixture("stlsq_cases.json");
  const nlohmann::json* normalized = nullptr;
  for (const auto& c : fixture["cases"])
    if (c["optimizer"]["normalize_columns"].get<bool>()) normalized = &c;
  REQUIRE(normalized != nullptr);
  Problem p = FromFixture(*normalized);
  const StlsqOptions options = OptionsFromFixture((*normalized)["optimizer"]);
  const FitResult a = FitStlsq(p.theta, p.ydot, options);
  // Column 3 (thdot) a thousand times larger: its coefficient a thousand times smaller, the
  // rest unchanged, because the threshold applies to the normalised columns.
  Eigen::MatrixXd scaled = p.theta;
  scaled.col(3) *= 1000.0;
  const FitResult b = FitStlsq(scaled, p.ydot, options);
  Eigen::MatrixXd back = b.coefficients;
  back.col(3) *= 1000.0;
  CAPTURE(Str(a.coefficients), Str(back));
  REQUIRE(b.support.size() == a.support.size());
  CHECK(b.support == a.support);
  CHECK(MaxScaledDiff(back, a.coefficients) < 1e-9);
}

TEST_CASE("STLSQ: max_iter bounds the thresholding passes", "[stlsq]") {
  const Synthetic s = MakeSynthetic(8);
  StlsqOptions options;
  options.threshold = 0.3;
  options.max_iter = 1;
  const FitResult one = FitStlsq(s.theta, s.y, options);
  CHECK(one.iterations == 1);
  options.max_iter = 20;
  const FitResult many = FitStlsq(s.theta, s.y, options);
  CHECK(many.iterations >= 1);
  CHECK(many.iterations <= 20);
}

TEST_CASE("STLSQ: rmse, samples and support describe the fit", "[stlsq]") {
  const Synthetic s = MakeSynthetic(9);
  const FitResult fit = FitStlsq(s.theta, s.y, StlsqOptions{});
  CHECK(fit.samples == 120);
  REQUIRE(fit.support.rows() == 2);
  REQUIRE(fit.support.cols() == 6);
  CHECK(fit.support == (fit.coefficients.array() != 0.0).matrix());
  CHECK(fit.nonzero == static_cast<int>(fit.support.count()));
  REQUIRE(fit.rmse.size() == 2);
  CHECK(MaxScaledDiff(fit.rmse, Rmse(s.theta, s.y, fit.coefficients)) < 1e-12);
  CHECK(fit.rmse(0) == Approx(0.01).epsilon(0.2));  // the noise level
}

TEST_CASE("STLSQ: fewer samples than features uses minimum-norm solutions", "[stlsq]") {
  // Rank-deficient everywhere: every fit is interpolating, with finite coefficients.
  Rng rng(10);
  Eigen::MatrixXd theta(3, 8), y(3, 1);
  for (Eigen::Index i = 0; i < theta.size(); ++i) theta(i) = rng.Normal();
  for (Eigen::Index i = 0; i < y.size(); ++i) y(i) = rng.Normal();
  StlsqOptions options;
  options.threshold = 0.0;  // keep everything: the result is lstsq's minimum-norm solution
  const FitResult fit = FitStlsq(theta, y, options);
  REQUIRE(fit.coefficients.allFinite());
  const Eigen::VectorXd min_norm =
      theta.completeOrthogonalDecomposition().solve(y).col(0);  // the pseudo-inverse solution
  CHECK(MaxScaledDiff(fit.coefficients.row(0).transpose(), min_norm) < 1e-9);
}

TEST_CASE("FitRidge equals the closed-form ridge solution", "[stlsq][ls]") {
  const Synthetic s = MakeSynthetic(11);
  for (double alpha : {0.0, 1e-4, 0.5, 30.0}) {
    CAPTURE(alpha);
    RidgeOptions options;
    options.alpha = alpha;
    REQUIRE_FALSE(options.Validate());
    const FitResult fit = FitRidge(s.theta, s.y, options);
    Eigen::MatrixXd a = s.theta.transpose() * s.theta;
    a.diagonal().array() += alpha;
    const Eigen::MatrixXd want = a.ldlt().solve(s.theta.transpose() * s.y).transpose();
    REQUIRE(fit.coefficients.rows() == 2);
    REQUIRE(fit.coefficients.cols() == 6);
    CHECK(MaxScaledDiff(fit.coefficients, want) < 1e-10);
    CHECK(fit.iterations == 0);
    CHECK(fit.samples == 120);
    CHECK(fit.nonzero == static_cast<int>(fit.support.count()));
    CHECK(MaxScaledDiff(fit.rmse, Rmse(s.theta, s.y, fit.coefficients)) < 1e-12);
  }
  CHECK(RidgeOptions{}.alpha == 1e-4);
}

TEST_CASE("STLSQ and ridge options: defaults and validation", "[stlsq]") {
  const StlsqOptions d;
  CHECK(d.threshold == 0.1);
  CHECK(d.alpha == 0.05);
  CHECK(d.max_iter == 20);
  CHECK_FALSE(d.normalize_columns);
  CHECK(d.unbias);
  CHECK_FALSE(d.Validate());

  auto message = [](auto mutate) {
    StlsqOptions o;
    mutate(o);
    const Issue issue = o.Validate();
    return issue ? issue->Sentence() : std::string();
  };
  CHECK(message([](StlsqOptions& o) { o.threshold = -0.1; }).find("threshold") !=
        std::string::npos);
  CHECK(message([](StlsqOptions& o) { o.threshold = NAN; }).find("threshold") != std::string::npos);
  CHECK(message([](StlsqOptions& o) { o.alpha = -1.0; }).find("alpha") != std::string::npos);
  CHECK(message([](StlsqOptions& o) { o.max_iter = 0; }).find("max_iter") != std::string::npos);
  RidgeOptions r;
  r.alpha = -1.0;
  REQUIRE(r.Validate());
  CHECK(r.Validate()->field == "alpha");
}

}  // namespace
}  // namespace sindyrl
