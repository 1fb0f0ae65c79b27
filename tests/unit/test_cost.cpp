// Stage cost terms with known values.

#include <catch2/catch.hpp>
#include <cmath>

#include "cost/cost.hpp"

namespace sindyrl {
namespace {

constexpr double kPi = M_PI;

Eigen::VectorXd Vec(std::initializer_list<double> v) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double x : v) out(i++) = x;
  return out;
}

CostTerm StateTerm(int index, double target, double weight) {
  CostTerm t;
  t.kind = CostTerm::Kind::kState;
  t.index = index;
  t.target = target;
  t.weight = weight;
  return t;
}

CostTerm AngleTerm(int cos_index, int sin_index, double target, double weight) {
  CostTerm t;
  t.kind = CostTerm::Kind::kAngle;
  t.index = cos_index;
  t.sin_index = sin_index;
  t.target = target;
  t.weight = weight;
  return t;
}

CostTerm ActionTerm(int index, double weight) {
  CostTerm t;
  t.kind = CostTerm::Kind::kAction;
  t.index = index;
  t.weight = weight;
  return t;
}

TEST_CASE("WrapAngle maps into -pi < a <= pi", "[cost]") {
  CHECK(WrapAngle(0.0) == 0.0);
  CHECK(WrapAngle(1.0) == Approx(1.0));
  CHECK(WrapAngle(kPi) == Approx(kPi));
  CHECK(WrapAngle(-kPi) == Approx(kPi));  // −π is outside the interval
  CHECK(WrapAngle(3 * kPi) == Approx(kPi));
  CHECK(WrapAngle(1.5 * kPi) == Approx(-0.5 * kPi));
  CHECK(WrapAngle(-1.5 * kPi) == Approx(0.5 * kPi));
  CHECK(WrapAngle(7.0) == Approx(7.0 - 2 * kPi));
  CHECK(WrapAngle(-7.0) == Approx(-7.0 + 2 * kPi));
  CHECK(WrapAngle(100.0) == Approx(100.0 - 32 * kPi));
  for (double a = -20.0; a <= 20.0; a += 0.37) {
    const double w = WrapAngle(a);
    CAPTURE(a, w);
    CHECK(w > -kPi);
    CHECK(w <= kPi);
    CHECK(std::remainder(a - w, 2 * kPi) == Approx(0.0).margin(1e-12));
  }
}

TEST_CASE("cost: state term", "[cost]") {
  const Cost cost({StateTerm(1, 2.0, 3.0)});
  CHECK(cost.Evaluate(Vec({0.0, 5.0}), Vec({}), 0.0) == Approx(27.0));
  CHECK(cost.Evaluate(Vec({9.0, 2.0}), Vec({}), 0.0) == 0.0);
  CHECK(cost.Evaluate(Vec({0.0, -1.0}), Vec({}), 4.0) == Approx(27.0));
}

TEST_CASE("cost: state term with a sine reference", "[cost]") {
  CostTerm t;
  t.kind = CostTerm::Kind::kStateReference;
  t.index = 0;
  t.reference = SineReference{2.0, 4.0, 0.5, 1.0};  // amplitude, period, phase, offset
  t.weight = 0.5;
  const double time = 1.3;
  const double r = 1.0 + 2.0 * std::sin(2 * kPi * time / 4.0 + 0.5);
  CHECK(t.reference(time) == Approx(r));
  CHECK(t.reference.Rate(time) ==
        Approx(2.0 * 2 * kPi / 4.0 * std::cos(2 * kPi * time / 4.0 + 0.5)));
  const Cost cost({t});
  CHECK(cost.Evaluate(Vec({3.0}), Vec({}), time) == Approx(0.5 * (3.0 - r) * (3.0 - r)));
  // The benchmark oscillator's reference: sin(2πt/10), zero at t = 0, one at t = 2.5.
  const SineReference osc{1.0, 10.0, 0.0, 0.0};
  CHECK(osc(0.0) == Approx(0.0).margin(1e-15));
  CHECK(osc(2.5) == Approx(1.0));
  CHECK(osc.Rate(0.0) == Approx(2 * kPi / 10.0));
}

TEST_CASE("cost: angle term wraps across +-pi", "[cost]") {
  const double deg = kPi / 180.0;
  const Cost upright({AngleTerm(0, 1, kPi, 1.0)});
  auto at = [](double th, double radius = 1.0) {
    return Vec({radius * std::cos(th), radius * std::sin(th), 0.0});
  };
  // θ = −179° is 1° from the target π, not 359°.
  CHECK(upright.Evaluate(at(-179 * deg), Vec({}), 0.0) == Approx(1 * deg * 1 * deg));
  CHECK(upright.Evaluate(at(179 * deg), Vec({}), 0.0) == Approx(1 * deg * 1 * deg));
  CHECK(upright.Evaluate(at(kPi), Vec({}), 0.0) == Approx(0.0).margin(1e-24));
  CHECK(upright.Evaluate(at(0.0), Vec({}), 0.0) == Approx(kPi * kPi));
  // atan2 ignores the radius (a model state a little off the circle).
  CHECK(upright.Evaluate(at(-179 * deg, 1.3), Vec({}), 0.0) == Approx(1 * deg * 1 * deg));
  // Target −π means the same angle as π.
  const Cost minus_pi({AngleTerm(0, 1, -kPi, 2.0)});
  CHECK(minus_pi.Evaluate(at(179 * deg), Vec({}), 0.0) == Approx(2.0 * deg * deg));
  // Indices other than (0, 1), weight applied.
  const Cost swapped({AngleTerm(2, 0, 0.5, 4.0)});
  const Eigen::VectorXd x = Vec({std::sin(0.2), 7.0, std::cos(0.2)});
  CHECK(swapped.Evaluate(x, Vec({}), 0.0) == Approx(4.0 * 0.3 * 0.3));
}

TEST_CASE("cost: action term and a sum of terms", "[cost]") {
  const Cost action({ActionTerm(1, 0.001)});
  CHECK(action.Evaluate(Vec({1.0}), Vec({5.0, 3.0}), 0.0) == Approx(0.009));
  // The benchmark pendulum's ℓ = wrap(θ − π)² + 0.1·θ̇² + 0.001·u².
  const Cost pendulum({AngleTerm(0, 1, kPi, 1.0), StateTerm(2, 0.0, 0.1), ActionTerm(0, 0.001)});
  const double th = 2.0, thdot = -1.5, u = 3.0;
  const double want = (th - kPi) * (th - kPi) + 0.1 * thdot * thdot + 0.001 * u * u;
  CHECK(pendulum.Evaluate(Vec({std::cos(th), std::sin(th), thdot}), Vec({u}), 0.0) == Approx(want));
  CHECK(Cost().Evaluate(Vec({1.0}), Vec({1.0}), 0.0) == 0.0);
}

TEST_CASE("cost: Accumulate adds each row's cost", "[cost]") {
  CostTerm ref;
  ref.kind = CostTerm::Kind::kStateReference;
  ref.index = 0;
  ref.reference = SineReference{1.0, 10.0, 0.0, 0.0};
  ref.weight = 1.0;
  const Cost cost({ref, StateTerm(1, 1.0, 0.5), ActionTerm(0, 0.01)});
  Eigen::MatrixXd x(3, 2), u(3, 1);
  x << 0.1, 2.0,  //
      -0.4, 1.0,  //
      1.5, -3.0;
  u << 1.0, -2.0, 0.5;
  Eigen::VectorXd total = Vec({1.0, 2.0, 3.0});
  const double t = 2.0;
  cost.Accumulate(x, u, t, &total);
  for (Eigen::Index i = 0; i < 3; ++i) {
    CAPTURE(i);
    const double want = cost.Evaluate(x.row(i).transpose(), u.row(i).transpose(), t);
    CHECK(total(i) == Approx(static_cast<double>(i + 1) + want));
  }
  const double r = std::sin(2 * kPi * t / 10.0);
  CHECK(cost.Evaluate(Vec({0.1, 2.0}), Vec({1.0}), t) ==
        Approx((0.1 - r) * (0.1 - r) + 0.5 * 1.0 + 0.01));
}

}  // namespace
}  // namespace sindyrl
