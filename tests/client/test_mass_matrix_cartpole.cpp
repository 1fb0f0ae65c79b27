// The mass-matrix fit against the cart-pole simulator's own accelerations
// (CartpoleAcceleration): the six terms of
//   ẍ + (m·l/2)/(M + m)·cos θ·θ̈ = u/(M + m) − b/(M + m)·ẋ + (m·l/2)/(M + m)·sin θ·θ̇²,
//   θ̈ + 3/(2l)·cos θ·ẍ = −3g/(2l)·sin θ,
// with M = m = l = 0.5, g = 9.82, b = 0.1: 0.125; 1, −0.1, 0.125; 3, −29.46 (derived from the
// simulator's constants, which the fit must read off its rational accelerations).

#include <catch2/catch.hpp>
#include <cmath>

#include "core/random.hpp"
#include "envs.hpp"
#include "mechanics/mass_matrix_fit.hpp"

using namespace sindyrl;

namespace {

int Index(const std::vector<std::string>& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  REQUIRE(it != names.end());
  return static_cast<int>(it - names.begin());
}

}  // namespace

TEST_CASE("mass-matrix SINDy reads the cart-pole's constants off exact accelerations",
          "[mass_matrix]") {
  Mechanics mech;
  mech.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{2, 3}}};
  mech.velocities = {1, 4};
  const auto basis = std::make_shared<const MassMatrixBasis>(
      mech, std::vector<std::string>{"x", "xdot", "cos_th", "sin_th", "thdot"},
      std::vector<std::string>{"u"});
  Rng rng(0);
  const int n = 400;
  Eigen::MatrixXd x(n, 5), u(n, 1), y = Eigen::MatrixXd::Zero(n, 5);
  for (int i = 0; i < n; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI), v = rng.Uniform(-3, 3), w = rng.Uniform(-8, 8);
    u(i, 0) = rng.Uniform(-10, 10);
    x.row(i) << rng.Uniform(-2, 2), v, std::cos(th), std::sin(th), w;
    const CartpoleAccel a = CartpoleAcceleration(v, std::cos(th), std::sin(th), w, u(i, 0));
    y(i, 1) = a.xddot;
    y(i, 4) = a.thddot;
  }
  MassMatrixFitOptions o;
  o.stlsq.threshold = 0.01;
  o.stlsq.alpha = 1e-5;
  const auto model = FitMassMatrix(basis, x, u, y, Eigen::VectorXd(), o);
  const std::vector<std::string> f = model->features();
  const Eigen::MatrixXd& xi = model->coefficients();
  CHECK(model->fit().nonzero == 6);
  CHECK(model->lhs_coefficients(0)(2) == Approx(0.125).epsilon(1e-6));
  CHECK(model->lhs_coefficients(1)(2) == Approx(3.0).epsilon(1e-6));
  CHECK(xi(1, Index(f, "u")) == Approx(1.0).epsilon(1e-6));
  CHECK(xi(1, Index(f, "xdot")) == Approx(-0.1).epsilon(1e-6));
  CHECK(xi(1, Index(f, "sin_th thdot^2")) == Approx(0.125).epsilon(1e-6));
  CHECK(xi(4, Index(f, "sin_th")) == Approx(-29.46).epsilon(1e-6));
  CHECK(model->equations()[1] ==
        "(xdot)' + 0.125 cos_th (thdot)' = 1.000 u + -0.100 xdot + 0.125 sin_th thdot^2");
  CHECK(model->equations()[4] == "(thdot)' + 3.000 cos_th (xdot)' = -29.460 sin_th");
  // The learned model's Derivative is the simulator's, rational in cos θ.
  ModelScratch scratch;
  Eigen::MatrixXd xdot;
  model->Derivative(x, u, 0.0, &xdot, &scratch);
  CHECK((xdot.col(1) - y.col(1)).cwiseAbs().maxCoeff() < 1e-6);
  CHECK((xdot.col(4) - y.col(4)).cwiseAbs().maxCoeff() < 1e-6);
}
