// The Gram (sufficient-statistics) fits against the exact ones and PySINDy's fixtures, the
// condition-number rule, and the sliding-window statistics against a fresh build.

#include <catch2/catch.hpp>
#include <cmath>

#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "optimizer/gram_stlsq.hpp"
#include "optimizer/stlsq.hpp"
#include "replay/window_stats.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

FitRows Rows(const FeatureLibrary* library, double dt) {
  FitRows r;
  r.library = library;
  r.dt = dt;
  return r;
}

using Names = std::vector<std::string>;
using test::MaxScaledDiff;
using test::Str;
using test::ToMatrix;

constexpr double kAgree = 1e-9;

struct Data {
  Eigen::MatrixXd theta, y;
};

// Oscillator-like data, degree-3 library over (p, v, u) uniform in a box: well conditioned.
Data Oscillator(int rows, uint64_t seed, double noise = 0.01) {
  Rng rng(seed);
  Eigen::MatrixXd z(rows, 3);
  Data d;
  d.y.resize(rows, 2);
  for (int i = 0; i < rows; ++i) {
    const double p = rng.Uniform(-1.5, 1.5), v = rng.Uniform(-1.5, 1.5), u = rng.Uniform(-4, 4);
    z.row(i) << p, v, u;
    d.y(i, 0) = v + noise * rng.Normal();
    d.y(i, 1) = -2.0 * p - 0.3 * v + u + noise * rng.Normal();
  }
  LibraryOptions lib;
  lib.polynomial_degree = 3;
  FeatureLibrary(lib, {"p", "v", "u"}).Evaluate(z, &d.theta);
  return d;
}

// Noise-free pendulum observations (cos θ, sin θ, θ̇) and u, degree-2 library: the columns
// 1, cos², sin² are exactly dependent, so ΘᵀΘ is singular.
Data UnitCirclePendulum(int rows, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd x(rows, 3), u(rows, 1);
  Data d;
  d.y.resize(rows, 3);
  for (int i = 0; i < rows; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI), w = rng.Uniform(-2, 2), a = rng.Uniform(-4, 4);
    x.row(i) << std::cos(th), std::sin(th), w;
    u(i, 0) = a;
    d.y.row(i) << -std::sin(th) * w, std::cos(th) * w, -0.1 * w - 9.81 * std::sin(th) + a;
  }
  LibraryOptions lib;
  lib.polynomial_degree = 2;
  FeatureLibrary(lib, {"cos_th", "sin_th", "thdot", "u"}).Evaluate(x, u, &d.theta);
  return d;
}

void CheckSameFit(const FitResult& gram, const FitResult& exact) {
  CAPTURE(Str(gram.coefficients), Str(exact.coefficients));
  REQUIRE(gram.coefficients.rows() == exact.coefficients.rows());
  REQUIRE(gram.coefficients.cols() == exact.coefficients.cols());
  CHECK(MaxScaledDiff(gram.coefficients, exact.coefficients) <= kAgree);
  CHECK(gram.support == exact.support);
  CHECK(gram.nonzero == exact.nonzero);
  CHECK(gram.iterations == exact.iterations);
  CHECK(gram.samples == exact.samples);
  REQUIRE(gram.rmse.size() == exact.rmse.size());
  // rmse from the statistics is exact to ~ε·Σy² (see gram_stlsq.hpp), not relative to itself.
  CHECK(MaxScaledDiff(gram.rmse, exact.rmse) <= 1e-6);
}

TEST_CASE("GramStats::FromData holds the normal equations", "[gram]") {
  const Data d = Oscillator(300, 1);
  const GramStats s = GramStats::FromData(d.theta, d.y);
  CHECK(s.samples == 300);
  CHECK(s.features() == 20);
  CHECK(s.targets() == 2);
  CHECK(MaxScaledDiff(s.gram, d.theta.transpose() * d.theta) < 1e-12);
  CHECK(s.gram == s.gram.transpose());
  CHECK(MaxScaledDiff(s.cross, d.theta.transpose() * d.y) < 1e-12);
  CHECK(MaxScaledDiff(s.yy, d.y.colwise().squaredNorm().transpose()) < 1e-12);
}

TEST_CASE("Gram STLSQ equals the exact STLSQ on well-conditioned data", "[gram]") {
  const Data d = Oscillator(2000, 2);
  const GramStats s = GramStats::FromData(d.theta, d.y);
  REQUIRE(GramPathApplies(s, 0.0, 1.0));
  StlsqOptions o;
  o.threshold = GENERATE(0.05, 0.1, 0.5);
  o.alpha = GENERATE(1e-4, 0.05, 5.0);
  o.normalize_columns = GENERATE(false, true);
  o.unbias = GENERATE(true, false);
  if (o.normalize_columns) o.threshold *= 20.0;  // scaled units: column norms are ~20-40
  CAPTURE(o.threshold, o.alpha, o.normalize_columns, o.unbias);
  const FitResult exact = FitStlsq(d.theta, d.y, o);
  const std::optional<FitResult> gram = TryFitStlsqGram(s, o);
  REQUIRE(gram.has_value());
  CheckSameFit(*gram, exact);
}

TEST_CASE("Gram STLSQ recovers the oscillator with PySINDy's stop rule", "[gram]") {
  const Data d = Oscillator(1000, 3, 0.0);
  StlsqOptions o;
  o.threshold = 0.05;
  o.alpha = 1e-4;
  const FitResult fit = FitStlsqGram(GramStats::FromData(d.theta, d.y), o);
  // Features 0..3: 1, p, v, u. Noise-free: exactly p' = v, v' = −2p − 0.3v + u.
  Eigen::MatrixXd want = Eigen::MatrixXd::Zero(2, 20);
  want(0, 2) = 1.0;
  want(1, 1) = -2.0;
  want(1, 2) = -0.3;
  want(1, 3) = 1.0;
  CAPTURE(Str(fit.coefficients));
  CHECK(MaxScaledDiff(fit.coefficients, want) < 1e-10);
  CHECK(fit.nonzero == 4);
  CHECK(fit.rmse.maxCoeff() < 1e-6);
  // The first pass prunes to the true support, the second finds the same pattern and stops.
  CHECK(fit.iterations == 2);
  CHECK(fit.iterations == FitStlsq(d.theta, d.y, o).iterations);
}

TEST_CASE("Gram STLSQ: all terms pruned and max_iter as in the exact fit", "[gram]") {
  const Data d = Oscillator(500, 4);
  const GramStats s = GramStats::FromData(d.theta, d.y);
  StlsqOptions o;
  o.threshold = 1e6;
  const FitResult none = FitStlsqGram(s, o);
  CHECK(none.coefficients.isZero(0.0));
  CHECK(none.nonzero == 0);
  CheckSameFit(none, FitStlsq(d.theta, d.y, o));
  // Nothing predicted: the rmse is the rms of y.
  CHECK(MaxScaledDiff(none.rmse, (d.y.colwise().squaredNorm().transpose() / 500.0).cwiseSqrt()) <
        1e-12);
  o.threshold = 0.5;
  o.max_iter = 1;
  const FitResult one = FitStlsqGram(s, o);
  CHECK(one.iterations == 1);
  CheckSameFit(one, FitStlsq(d.theta, d.y, o));
}

TEST_CASE("Gram STLSQ matches PySINDy on every fixture the rule admits", "[gram][reference]") {
  const auto fixture = test::LoadFixture("stlsq_cases.json");
  int admitted = 0, refused = 0;
  for (const auto& c : fixture["cases"]) {
    Names vars = c["state_names"].get<Names>();
    for (const auto& a : c["action_names"]) vars.push_back(a.get<std::string>());
    LibraryOptions lib;
    lib.polynomial_degree = c["library"]["polynomial_degree"].get<int>();
    lib.include_bias = c["library"]["include_bias"].get<bool>();
    FeatureLibrary library(lib, vars);
    nlohmann::json xs = nlohmann::json::array(), us = xs, xn = xs;
    for (const auto& t : c["transitions"]) {
      xs.push_back(t["x"]);
      us.push_back(t["u"]);
      xn.push_back(t["x_next"]);
    }
    const Eigen::MatrixXd x = ToMatrix(xs), u = ToMatrix(us), x_next = ToMatrix(xn);
    Eigen::MatrixXd theta;
    library.Evaluate(x, u, &theta);
    const Eigen::MatrixXd ydot = (x_next - x) / c["dt"].get<double>();
    const auto& o = c["optimizer"];
    StlsqOptions options;
    options.threshold = o["threshold"];
    options.alpha = o["alpha"];
    options.max_iter = o["max_iter"];
    options.normalize_columns = o["normalize_columns"];
    options.unbias = o["unbias"];

    const std::string name = c["name"];
    CAPTURE(name, ScaledCondition(GramStats::FromData(theta, ydot).gram));
    const std::optional<FitResult> fit = TryFitStlsqGram(GramStats::FromData(theta, ydot), options);
    if (!fit) {
      ++refused;
      continue;
    }
    ++admitted;
    const Eigen::MatrixXd want = ToMatrix(c["expected"]["coefficients"]);
    CAPTURE(Str(fit->coefficients), Str(want));
    CHECK(MaxScaledDiff(fit->coefficients, want) <= kAgree);
    CHECK((fit->coefficients.array() == 0.0).matrix() == (want.array() == 0.0).matrix());
    CHECK(fit->iterations == c["expected"]["iterations"].get<int>());
    CHECK(FormatEquations(fit->coefficients, library.names(), c["state_names"].get<Names>()) ==
          c["expected"]["equations"].get<Names>());
  }
  // The oscillator cases are well conditioned; the pendulum's degree-2 library on (noisy)
  // unit-circle data and the underdetermined case are not.
  CHECK(admitted >= 2);
  CHECK(refused >= 1);
}

TEST_CASE("The rule sends the unit-circle pendulum to the exact path", "[gram]") {
  const Data d = UnitCirclePendulum(400, 5);
  const GramStats s = GramStats::FromData(d.theta, d.y);
  CAPTURE(ScaledCondition(s.gram));
  CHECK(ScaledCondition(s.gram) > 1e12);  // singular up to rounding: 1 = cos² + sin²
  CHECK_FALSE(GramPathApplies(s, 0.0, 1.0));
  CHECK_FALSE(TryFitStlsqGram(s, StlsqOptions{}).has_value());
  // Ridge's α makes it well posed, so the Gram path is fine for "ls".
  RidgeOptions r;
  r.alpha = 1.0;
  CHECK(GramPathApplies(s, r.alpha, 1.0));
  // The exact path still fits it (minimum-norm least squares).
  StlsqOptions o;
  o.threshold = 0.05;
  o.alpha = 1e-4;
  CHECK(FitStlsq(d.theta, d.y, o).coefficients.allFinite());
}

TEST_CASE("The rule: sample count, drift and non-finite statistics", "[gram]") {
  const Data d = Oscillator(400, 6);
  const GramStats s = GramStats::FromData(d.theta, d.y);
  const double kappa = ScaledCondition(s.gram);
  CAPTURE(kappa);
  REQUIRE(kappa > 1.0);
  REQUIRE(kappa < kMaxGramCondition);
  CHECK(GramPathApplies(s, 0.0, 1.0));
  CHECK_FALSE(GramPathApplies(s, 0.0, 1.01 * kMaxGramCondition / kappa));
  CHECK_FALSE(GramPathApplies(s, 0.0, std::nan("")));
  // Fewer rows than features: singular, whatever the numbers say.
  const GramStats few = GramStats::FromData(d.theta.topRows(10), d.y.topRows(10));
  CHECK_FALSE(GramPathApplies(few, 0.0, 1.0));
  // A zero column: no scaled condition number.
  Eigen::MatrixXd theta = d.theta;
  theta.col(5).setZero();
  CHECK(std::isinf(ScaledCondition(GramStats::FromData(theta, d.y).gram)));
  Eigen::MatrixXd bad = s.gram;
  bad(0, 0) = std::nan("");
  CHECK(std::isinf(ScaledCondition(bad)));
  // A scale change of a column leaves the scaled condition number alone.
  theta = d.theta;
  theta.col(3) *= 1e4;
  CHECK(ScaledCondition(GramStats::FromData(theta, d.y).gram) == Approx(kappa).epsilon(1e-6));
  GramStats broken = s;
  broken.samples = 0;
  CHECK_THROWS_AS(FitStlsqGram(broken, StlsqOptions{}), Error);
}

TEST_CASE("Gram ridge equals FitRidge", "[gram][ls]") {
  const Data d = Oscillator(800, 7);
  const GramStats s = GramStats::FromData(d.theta, d.y);
  for (double alpha : {0.0, 1e-4, 0.5, 30.0}) {
    CAPTURE(alpha);
    RidgeOptions o;
    o.alpha = alpha;
    const std::optional<FitResult> gram = TryFitRidgeGram(s, o);
    REQUIRE(gram.has_value());
    CheckSameFit(*gram, FitRidge(d.theta, d.y, o));
  }
}

Eigen::MatrixXd UnitDiagonal(const Eigen::MatrixXd& g) {
  const Eigen::VectorXd d = g.diagonal().cwiseSqrt().cwiseInverse();
  return d.asDiagonal() * g * d.asDiagonal();
}

// Noise-free oscillator data with two extra columns unrelated to y that are nearly equal:
// κ(Ĝ) ~ 1/δ², far past the rule, while every decision STLSQ takes is clear.
Data NearlyDependent(int rows, double delta) {
  Data d = Oscillator(rows, 11, 0.0);
  Rng rng(12);
  Eigen::MatrixXd theta(rows, d.theta.cols() + 2);
  theta.leftCols(d.theta.cols()) = d.theta;
  for (int i = 0; i < rows; ++i) {
    const double z = rng.Uniform(-1, 1);
    theta(i, d.theta.cols()) = z;
    theta(i, d.theta.cols() + 1) = z + delta * rng.Uniform(-1, 1);
  }
  d.theta = theta;
  return d;
}

TEST_CASE("The support condition fits what the rule refuses when every decision is clear",
          "[gram][support]") {
  const Data d = NearlyDependent(2000, 1e-4);
  const GramStats s = GramStats::FromData(d.theta, d.y);
  StlsqOptions o;
  o.threshold = 0.05;
  o.alpha = GENERATE(1e-5, 1e-3);
  o.normalize_columns = GENERATE(false, true);
  if (o.normalize_columns) o.threshold *= 20.0;  // scaled units: column norms are ~20-40
  CAPTURE(o.alpha, o.normalize_columns, ScaledCondition(s.gram));
  REQUIRE(ScaledCondition(s.gram) > kMaxGramCondition);
  CHECK_FALSE(TryFitStlsqGram(s, o).has_value());
  double condition = NAN;
  const std::optional<FitResult> gram = TryFitStlsqGramSupport(s, o, 1.0, &condition);
  REQUIRE(gram.has_value());
  CheckSameFit(*gram, FitStlsq(d.theta, d.y, o));
  CHECK(gram->nonzero == 4);
  // Written back: κ of the ridge passes' matrix (scaled columns take α on a unit diagonal).
  CHECK(condition == ScaledCondition(o.normalize_columns ? UnitDiagonal(s.gram) : s.gram, o.alpha));
  if (!o.normalize_columns) CHECK(condition > kMaxGramCondition);
  // A bound the caller gives is used, and the drift multiplies it.
  double huge = 2 * kMaxSupportCondition;
  CHECK_FALSE(TryFitStlsqGramSupport(s, o, 1.0, &huge).has_value());
  CHECK_FALSE(TryFitStlsqGramSupport(s, o, 1.01 * kMaxSupportCondition / condition).has_value());
  CHECK_FALSE(TryFitStlsqGramSupport(s, o, std::nan("")).has_value());
}

TEST_CASE("The support condition refuses a decision on the threshold", "[gram][support]") {
  const Data d = NearlyDependent(2000, 1e-4);
  const GramStats s = GramStats::FromData(d.theta, d.y);
  StlsqOptions o;
  o.threshold = 0.05;
  o.alpha = 1e-5;
  o.max_iter = 1;
  o.unbias = false;
  const FitResult first = FitStlsqGram(s, o);  // the first ridge pass's weights, thresholded
  REQUIRE(first.coefficients(1, 2) == Approx(-0.3).epsilon(1e-6));
  o.max_iter = 20;
  o.unbias = true;
  REQUIRE(TryFitStlsqGramSupport(s, o).has_value());
  o.threshold = std::abs(first.coefficients(1, 2));  // v's weight: kept or not by rounding
  CHECK_FALSE(TryFitStlsqGramSupport(s, o).has_value());
  o.threshold *= 1.0 + 1e-3;  // clear again
  CHECK(TryFitStlsqGramSupport(s, o).has_value());
}

TEST_CASE("The support condition refuses an ill-conditioned final support", "[gram][support]") {
  // The two near-equal columns carry y's v term: both stay, and the unbias on them would
  // square their condition number.
  Data d = NearlyDependent(2000, 1e-4);
  d.y.col(1) += 0.5 * (d.theta.col(20) + d.theta.col(21));
  const GramStats s = GramStats::FromData(d.theta, d.y);
  StlsqOptions o;
  o.threshold = 0.05;
  o.alpha = 1e-5;
  o.unbias = GENERATE(true, false);  // without it, the last ridge pass on them is the result
  CAPTURE(o.unbias);
  CHECK_FALSE(TryFitStlsqGramSupport(s, o).has_value());
  // The exact fit is what the caller falls back to; the pair shares v's term.
  const FitResult exact = FitStlsq(d.theta, d.y, o);
  CHECK(exact.coefficients(1, 20) != 0.0);
  CHECK(exact.coefficients(1, 21) != 0.0);
}

// A buffer of oscillator-like transitions (p, v, u), pushed in batches of varying size.
struct Stream {
  Rng rng{8};
  Transition Next(double scale = 1.0) {
    Transition tr;
    tr.x = Eigen::Vector2d(scale * rng.Uniform(-1.5, 1.5), scale * rng.Uniform(-1.5, 1.5));
    tr.u = Eigen::VectorXd::Constant(1, rng.Uniform(-4, 4));
    const Eigen::Vector2d f(tr.x(1), -2 * tr.x(0) - 0.3 * tr.x(1) + tr.u(0));
    tr.x_next = tr.x + 0.05 * f + Eigen::Vector2d(1e-4 * rng.Normal(), 1e-4 * rng.Normal());
    return tr;
  }
};

// max |G − W|_jk / √(W_jj·W_kk): the error in the units that matter to the solve.
double ScaledGramDiff(const Eigen::MatrixXd& g, const Eigen::MatrixXd& want) {
  const Eigen::VectorXd d = want.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  return (d.asDiagonal() * (g - want) * d.asDiagonal()).cwiseAbs().maxCoeff();
}

GramStats Fresh(const FeatureLibrary& library, const ReplayBuffer& buffer, int64_t window,
                double dt) {
  const TransitionBatch b = buffer.Recent(window);
  Eigen::MatrixXd theta;
  library.Evaluate(b.x, b.u, &theta);
  return GramStats::FromData(theta, (b.x_next - b.x) / dt);
}

TEST_CASE("WindowStats follows a sliding window like a fresh build", "[gram][window]") {
  LibraryOptions lib;
  lib.polynomial_degree = GENERATE(2, 3);
  const FeatureLibrary library(lib, {"p", "v", "u"});
  // window 0: the whole buffer, which the ring bounds at its capacity.
  const int64_t window = GENERATE(int64_t{0}, int64_t{1}, int64_t{57}, int64_t{400});
  const int64_t capacity = 300;
  const int64_t effective = window > 0 ? std::min(window, capacity) : capacity;
  CAPTURE(lib.polynomial_degree.value(), window);
  ReplayBuffer buffer(2, 1, capacity);
  WindowStats stats(Rows(&library, 0.05), 2, window, capacity);
  CHECK(stats.window() == effective);
  Stream stream;
  Rng sizes(9);
  double max_drift = 1.0;
  for (int step = 0; step < 120; ++step) {
    // Mostly small batches, now and then one larger than the window.
    const int64_t n =
        step % 37 == 36 ? effective + 3 : 1 + static_cast<int64_t>(sizes.NextU64() % 9);
    stats.Retire(buffer, n);
    for (int64_t i = 0; i < n; ++i) buffer.Push(stream.Next());
    stats.Admit(buffer, n);
    max_drift = std::max(max_drift, stats.drift());

    const GramStats want = Fresh(library, buffer, window, 0.05);
    REQUIRE(stats.samples() == want.samples);
    REQUIRE(stats.samples() == std::min(effective, buffer.size()));
    CHECK(ScaledGramDiff(stats.stats().gram, want.gram) <= 1e-12);
    CHECK((stats.stats().cross - want.cross).cwiseAbs().maxCoeff() <=
          1e-12 * std::max(1.0, want.cross.cwiseAbs().maxCoeff()));
    CHECK(MaxScaledDiff(stats.stats().yy, want.yy) <= 1e-12);
  }
  CHECK(max_drift <= WindowStats::kMaxDrift);
  CHECK(stats.rebuilds() >= 1);
}

TEST_CASE("WindowStats: a sliding refit from the statistics equals the exact refit",
          "[gram][window]") {
  LibraryOptions lib;
  lib.polynomial_degree = 3;
  const FeatureLibrary library(lib, {"p", "v", "u"});
  ReplayBuffer buffer(2, 1, 10000);
  WindowStats stats(Rows(&library, 0.05), 2, 400, 10000);
  Stream stream;
  StlsqOptions o;
  o.threshold = 0.05;
  o.alpha = 1e-4;
  int fits = 0;
  for (int step = 0; step < 2000; ++step) {
    stats.Retire(buffer, 1);
    buffer.Push(stream.Next());
    stats.Admit(buffer, 1);
    if (step % 97 != 96 || buffer.size() < 400) continue;
    const std::optional<FitResult> gram = TryFitStlsqGram(stats.stats(), o, stats.drift());
    REQUIRE(gram.has_value());
    const TransitionBatch b = buffer.Recent(400);
    Eigen::MatrixXd theta;
    library.Evaluate(b.x, b.u, &theta);
    CheckSameFit(*gram, FitStlsq(theta, (b.x_next - b.x) / 0.05, o));
    ++fits;
  }
  CHECK(fits >= 10);
}

TEST_CASE("WindowStats rebuilds when large rows leave a window of small ones", "[gram][window]") {
  LibraryOptions lib;
  lib.polynomial_degree = 2;
  const FeatureLibrary library(lib, {"p", "v", "u"});
  ReplayBuffer buffer(2, 1, 1000);
  WindowStats stats(Rows(&library, 0.05), 2, 100, 1000);
  Stream stream;
  // 100 rows a thousand times larger, then small ones: subtracting the large rows would leave
  // the small window's statistics buried in rounding error without a rebuild.
  for (int i = 0; i < 100; ++i) {
    stats.Retire(buffer, 1);
    buffer.Push(stream.Next(1000.0));
    stats.Admit(buffer, 1);
  }
  for (int i = 0; i < 150; ++i) {
    stats.Retire(buffer, 1);
    buffer.Push(stream.Next(1e-3));
    stats.Admit(buffer, 1);
    CHECK(stats.drift() <= WindowStats::kMaxDrift);
  }
  const GramStats want = Fresh(library, buffer, 100, 0.05);
  CHECK(ScaledGramDiff(stats.stats().gram, want.gram) <= 1e-12);
}

TEST_CASE("WindowStats refuses to drift out of step with its buffer", "[gram][window]") {
  LibraryOptions lib;
  lib.polynomial_degree = 1;
  const FeatureLibrary library(lib, {"p", "v", "u"});
  ReplayBuffer buffer(2, 1, 50);
  WindowStats stats(Rows(&library, 0.05), 2, 20, 50);
  Stream stream;
  buffer.Push(stream.Next());  // pushed behind its back
  CHECK_THROWS_AS(stats.Retire(buffer, 1), Error);
  stats.Rebuild(buffer);
  CHECK(stats.samples() == 1);
  CHECK(stats.drift() == 1.0);
  CHECK_NOTHROW(stats.Retire(buffer, 1));
  CHECK_THROWS_AS(WindowStats(Rows(&library, 0.0), 2, 20, 50), Error);
}

}  // namespace
}  // namespace sindyrl
