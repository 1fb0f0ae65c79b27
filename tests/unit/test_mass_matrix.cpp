// Mass-matrix models (common/mechanics): the identity-reduced trig basis and r's library, the
// fit on exact accelerations of a known M(q)·ẇ = r (the cart-pole's terms and constants), the
// exact Jacobian against differences, Derivative against a direct solve, and the det-M guard.
// The cart-pole fit against the simulator's own accelerations is in
// tests/client/test_mass_matrix_cartpole.cpp.

#include <catch2/catch.hpp>
#include <cmath>

#include "core/random.hpp"
#include "mechanics/mass_matrix_fit.hpp"
#include "optimizer/gram_stlsq.hpp"
#include "session/session.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;

// Cart-pole: x, x_dot, cos_th, sin_th, thdot; u.
MassMatrixBasisPtr CartpoleBasis() {
  Mechanics m;
  m.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{2, 3}}};
  m.velocities = {1, 4};
  return std::make_shared<const MassMatrixBasis>(
      m, Names{"x", "x_dot", "cos_th", "sin_th", "thdot"}, Names{"u"});
}

// Cart with two poles: x, c1, s1, c2, s2, v, w1, w2; u.
MassMatrixBasisPtr DoubleBasis() {
  Mechanics m;
  m.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{1, 2}},
                   Coordinate{-1, AnglePair{3, 4}}};
  m.velocities = {5, 6, 7};
  return std::make_shared<const MassMatrixBasis>(
      m, Names{"x", "c1", "s1", "c2", "s2", "v", "w1", "w2"}, Names{"u"});
}

int Index(const Names& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  REQUIRE(it != names.end());
  return static_cast<int>(it - names.begin());
}

// The cart-pole in the form the fit should find: ẍ + 0.125 c·θ̈ = u − 0.1 ẋ + 0.125 s·θ̇²,
// θ̈ + 3 c·ẍ = −29.46 s.
Eigen::Vector2d CartpoleTruth(double v, double c, double s, double w, double u) {
  Eigen::Matrix2d m;
  m << 1.0, 0.125 * c, 3.0 * c, 1.0;
  return m.partialPivLu().solve(Eigen::Vector2d(u - 0.1 * v + 0.125 * s * w * w, -29.46 * s));
}

struct Data {
  Eigen::MatrixXd x, u, y;
};

Data CartpoleData(int n, uint64_t seed) {
  Rng rng(seed);
  Data d{Eigen::MatrixXd(n, 5), Eigen::MatrixXd(n, 1), Eigen::MatrixXd::Zero(n, 5)};
  for (int i = 0; i < n; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI), v = rng.Uniform(-2, 2), w = rng.Uniform(-6, 6);
    const double u = rng.Uniform(-10, 10);
    d.x.row(i) << rng.Uniform(-1, 1), v, std::cos(th), std::sin(th), w;
    d.u(i, 0) = u;
    const Eigen::Vector2d a = CartpoleTruth(v, std::cos(th), std::sin(th), w, u);
    d.y(i, 1) = a(0);
    d.y(i, 4) = a(1);
  }
  return d;
}

TEST_CASE("the trig basis is identity-reduced and r's library is phi times the multipliers",
          "[mass_matrix]") {
  const MassMatrixBasisPtr b = CartpoleBasis();
  CHECK(b->trig().names() == Names{"1", "cos_th", "sin_th", "cos_th^2", "cos_th sin_th"});
  CHECK(b->force_size() == 5 * 7);  // φ × {1, u, x_dot, thdot, x_dot², x_dot thdot, thdot²}
  CHECK(b->row_columns() == 5 + 35);
  const Names f = b->force().names();
  CHECK(f[0] == "1");
  CHECK(f[5] == "u");
  CHECK(f[10] == "x_dot");
  CHECK(Index(f, "sin_th thdot^2") == 6 * 5 + 2);
  CHECK(b->lhs_name(1, 1) == "cos_th (thdot)'");
  CHECK(b->lhs_name(0, 0) == "(x_dot)'");

  const MassMatrixBasisPtr d = DoubleBasis();
  // 1, 4 of degree 1, C(5, 2) = 10 of degree 2 less s1², s2²: 13 (the 507 columns).
  CHECK(d->trig_size() == 13);
  for (const std::string& n : d->trig().names()) {
    CHECK(n.find("s1^2") == std::string::npos);
    CHECK(n.find("s2^2") == std::string::npos);
  }
  CHECK(3 * d->row_columns() == 507);
}

TEST_CASE("the fit on exact accelerations recovers the cart-pole's six terms", "[mass_matrix]") {
  const MassMatrixBasisPtr b = CartpoleBasis();
  const Data d = CartpoleData(400, 7);
  MassMatrixFitOptions o;
  o.stlsq.threshold = 0.01;
  o.stlsq.alpha = 1e-5;
  const auto model = FitMassMatrix(b, d.x, d.u, d.y, Eigen::VectorXd(), o);
  CHECK(model->fit().nonzero == 6);
  const Names f = b->force().names();
  const Eigen::MatrixXd& xi = model->coefficients();
  CHECK(xi(1, Index(f, "u")) == Approx(1.0).epsilon(1e-8));
  CHECK(xi(1, Index(f, "x_dot")) == Approx(-0.1).epsilon(1e-8));
  CHECK(xi(1, Index(f, "sin_th thdot^2")) == Approx(0.125).epsilon(1e-8));
  CHECK(xi(4, Index(f, "sin_th")) == Approx(-29.46).epsilon(1e-8));
  CHECK((xi.row(1).array() != 0).count() == 3);
  CHECK((xi.row(4).array() != 0).count() == 1);
  const Eigen::RowVectorXd l0 = model->lhs_coefficients(0), l1 = model->lhs_coefficients(1);
  CHECK(model->lhs_names(0)[2] == "cos_th (thdot)'");
  CHECK(l0(2) == Approx(0.125).epsilon(1e-8));
  CHECK(l1(2) == Approx(3.0).epsilon(1e-8));
  CHECK((l0.array() != 0).count() == 2);  // the fixed diagonal and cos_th (thdot)'
  CHECK((l1.array() != 0).count() == 2);
  // Kinematic rows exact.
  CHECK(xi(0, Index(f, "x_dot")) == 1.0);
  CHECK(xi(2, Index(f, "sin_th thdot")) == -1.0);
  CHECK(xi(3, Index(f, "cos_th thdot")) == 1.0);
  CHECK(model->equations()[1] ==
        "(x_dot)' + 0.125 cos_th (thdot)' = 1.000 u + -0.100 x_dot + 0.125 sin_th thdot^2");
  CHECK(model->equations()[4] == "(thdot)' + 3.000 cos_th (x_dot)' = -29.460 sin_th");
  CHECK(model->equations()[0] == "(x)' = 1.000 x_dot");
  CHECK(model->equations()[2] == "(cos_th)' = -1.000 sin_th thdot");
  // The velocity rows (this data's kinematic targets are 0, not the kinematics).
  CHECK(model->fit().rmse(1) < 1e-8);
  CHECK(model->fit().rmse(4) < 1e-8);
}

TEST_CASE("row weights reach every least-squares step of the fit", "[mass_matrix]") {
  // The older half of the rows comes from another system (the coupling 0.25 instead of 0.125);
  // weighted out, the fit is the newer half's exactly, and weighted in, it is not.
  const MassMatrixBasisPtr b = CartpoleBasis();
  Data d = CartpoleData(400, 9);
  for (int i = 0; i < 200; ++i) {
    const double c = d.x(i, 2), s = d.x(i, 3), v = d.x(i, 1), w = d.x(i, 4), u = d.u(i, 0);
    Eigen::Matrix2d m;
    m << 1.0, 0.25 * c, 3.0 * c, 1.0;
    const Eigen::Vector2d a =
        m.partialPivLu().solve(Eigen::Vector2d(u - 0.1 * v + 0.125 * s * w * w, -29.46 * s));
    d.y(i, 1) = a(0);
    d.y(i, 4) = a(1);
  }
  MassMatrixFitOptions o;
  o.stlsq.threshold = 0.01;
  o.stlsq.alpha = 1e-5;
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(400);
  weights.head(200).setZero();
  const auto newer = FitMassMatrix(b, d.x, d.u, d.y, weights, o);
  CHECK(newer->lhs_coefficients(0)(2) == Approx(0.125).epsilon(1e-8));
  CHECK(newer->fit().nonzero == 6);
  const auto all = FitMassMatrix(b, d.x, d.u, d.y, Eigen::VectorXd(), o);
  CHECK(std::abs(all->lhs_coefficients(0)(2) - 0.125) > 0.01);
}

TEST_CASE("an ensemble of bagged members aggregates A and Xi", "[mass_matrix]") {
  const MassMatrixBasisPtr b = CartpoleBasis();
  const Data d = CartpoleData(400, 4);
  MassMatrixFitOptions o;
  o.stlsq.threshold = 0.01;
  o.stlsq.alpha = 1e-5;
  EnsembleOptions e;
  e.n_models = 5;
  Rng rng(3);
  std::vector<std::vector<int64_t>> rows;
  for (int m = 0; m < e.n_models; ++m) rows.push_back(DrawMemberRows(e, 400, &rng));
  CHECK(rows[0] != rows[1]);
  const auto model =
      FitMassMatrixEnsemble(b, d.x, d.u, d.y, Eigen::VectorXd(), o, rows, e.aggregate);
  REQUIRE(model->ensemble_size() == 5);
  // Exact accelerations: every member is the truth, so the median is too.
  CHECK(model->fit().nonzero == 6);
  CHECK(model->lhs_coefficients(1)(2) == Approx(3.0).epsilon(1e-8));
  for (int m = 0; m < 5; ++m) {
    CHECK(model->mass_member(m).lhs_coefficients(0)(2) == Approx(0.125).epsilon(1e-8));
  }
  // A member's rows are its own: one fitted on the other system's rows differs.
  Data other = d;
  other.y.col(4) *= 2.0;
  const auto mixed = FitMassMatrixEnsemble(b, other.x, other.u, other.y, Eigen::VectorXd(), o, rows,
                                           EnsembleAggregate::kMean);
  Eigen::VectorXd x = d.x.row(0).transpose(), u = d.u.row(0).transpose();
  Eigen::MatrixXd a0, b0, a1, b1;
  mixed->member(0).Jacobian(x, u, 0.0, &a0, &b0);
  mixed->Jacobian(x, u, 0.0, &a1, &b1);
  CHECK(a0.allFinite());
  CHECK(b1.allFinite());
  CHECK(model->fit().rmse(4) < 1e-8);
}

TEST_CASE("ls fits the same form", "[mass_matrix]") {
  const Data d = CartpoleData(300, 3);
  MassMatrixFitOptions o;
  o.kind = ModelKind::kLs;
  o.ridge.alpha = 1e-10;
  const auto model = FitMassMatrix(CartpoleBasis(), d.x, d.u, d.y, Eigen::VectorXd(), o);
  CHECK(model->kind() == "ls");
  CHECK(model->lhs_coefficients(1)(2) == Approx(3.0).epsilon(1e-5));
}

// The statistics the learner keeps, built at once: the form's distinct columns, rows scaled by
// √weight.
GramStats StatsOf(const MassMatrixBasis& b, const Data& d, const Eigen::VectorXd& weights) {
  Eigen::MatrixXd theta, targets;
  MassMatrixColumns(b, d.x, d.u, d.y, &theta, &targets);
  REQUIRE(theta.cols() == MassMatrixColumnCount(b));
  REQUIRE(targets.cols() == b.nv());
  if (weights.size() == d.x.rows()) {
    theta = weights.cwiseSqrt().asDiagonal() * theta;
    targets = weights.cwiseSqrt().asDiagonal() * targets;
  }
  return GramStats::FromData(theta, targets);
}

void CheckSameModel(const MassMatrixModel& got, const MassMatrixModel& want) {
  CHECK(test::MaxScaledDiff(got.mass_coefficients(), want.mass_coefficients()) < 1e-9);
  CHECK(test::MaxScaledDiff(got.coefficients(), want.coefficients()) < 1e-9);
  CHECK(((got.coefficients().array() != 0) == (want.coefficients().array() != 0)).all());
  CHECK(((got.mass_coefficients().array() != 0) == (want.mass_coefficients().array() != 0)).all());
  CHECK(got.fit().nonzero == want.fit().nonzero);
  CHECK(got.fit().samples == want.fit().samples);
  CHECK(test::MaxScaledDiff(got.fit().rmse, want.fit().rmse) < 1e-9);
  CHECK(got.equations() == want.equations());
}

TEST_CASE("the fit from the distinct columns' statistics equals the fit from the rows",
          "[mass_matrix][mass_matrix_stats]") {
  const MassMatrixBasisPtr b = CartpoleBasis();
  CHECK(MassMatrixColumnCount(*b) == 2 * 5 + 35);
  Data d = CartpoleData(400, 9);
  for (int i = 0; i < 200; ++i) d.y.row(i) *= 1.5;  // an older half the weights leave out
  MassMatrixFitOptions o;
  o.stlsq.threshold = 0.01;
  o.stlsq.alpha = 1e-5;
  o.kind = GENERATE(ModelKind::kSindy, ModelKind::kLs);
  o.ridge.alpha = 1e-10;
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(400);
  weights.head(200).setZero();
  for (const Eigen::VectorXd& w : {Eigen::VectorXd(), weights}) {
    CAPTURE(ModelKindName(o.kind), w.size());
    int data_fits = -1;
    const auto got =
        FitMassMatrixFromStats(b, StatsOf(*b, d, w), 1.0, d.x, d.u, d.y, w, o, &data_fits);
    CheckSameModel(*got, *FitMassMatrix(b, d.x, d.u, d.y, w, o));
    if (o.kind == ModelKind::kSindy && w.size()) {
      CHECK(data_fits == 0);
      CHECK(got->fit().nonzero == 6);  // the newer half's system exactly
    }
  }
  // Statistics of other columns are a caller's bug.
  const GramStats other =
      GramStats::FromData(Eigen::MatrixXd::Ones(3, 4), Eigen::MatrixXd::Ones(3, 2));
  CHECK_THROWS_AS(FitMassMatrixFromStats(b, other, 1.0, d.x, d.u, d.y, {}, o), Error);
}

TEST_CASE("the fit from statistics keeps the det-M guard", "[mass_matrix][mass_matrix_stats]") {
  // M = [[1, c], [c, 1]] (det = sin²θ) on data with |cos θ| ≤ 0.9, as the guard's test below.
  const MassMatrixBasisPtr b = CartpoleBasis();
  Rng rng(5);
  Data d{Eigen::MatrixXd(300, 5), Eigen::MatrixXd(300, 1), Eigen::MatrixXd::Zero(300, 5)};
  for (int i = 0; i < 300; ++i) {
    double th = 0;
    do {
      th = rng.Uniform(-M_PI, M_PI);
    } while (std::abs(std::cos(th)) > 0.9);
    const double c = std::cos(th), s = std::sin(th);
    d.x.row(i) << 0.0, rng.Uniform(-2, 2), c, s, rng.Uniform(-3, 3);
    d.u(i, 0) = rng.Uniform(-5, 5);
    const Eigen::Vector2d a = (Eigen::Matrix2d() << 1.0, c, c, 1.0).finished().inverse() *
                              Eigen::Vector2d(d.u(i, 0), -9.0 * s);
    d.y(i, 1) = a(0);
    d.y(i, 4) = a(1);
  }
  MassMatrixFitOptions o;
  o.stlsq.threshold = 0.01;
  o.stlsq.alpha = 1e-8;
  try {
    FitMassMatrixFromStats(b, StatsOf(*b, d, {}), 1.0, d.x, d.u, d.y, {}, o);
    FAIL("the guard let a singular mass matrix through");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kNotReady);
    CHECK_THAT(e.what(), Catch::Contains("near singular"));
  }
}

TEST_CASE("Derivative solves M w' = r and the Jacobian is exact", "[mass_matrix]") {
  const MassMatrixBasisPtr b = DoubleBasis();
  Rng rng(11);
  const int nv = 3, k = b->trig_size();
  Eigen::MatrixXd mass = Eigen::MatrixXd::Zero(nv, nv * k);
  for (int i = 0; i < nv; ++i) {
    for (int j = 0; j < nv; ++j) {
      if (j == i) continue;
      for (int t = 0; t < k; ++t) mass(i, j * k + t) = rng.Uniform(-0.05, 0.05);
    }
  }
  FitResult fit;
  fit.coefficients = Eigen::MatrixXd::Zero(8, b->force_size());
  for (int i = 0; i < nv; ++i) {
    for (int t = 0; t < b->force_size(); ++t) fit.coefficients(5 + i, t) = rng.Uniform(-1, 1);
  }
  fit.coefficients(0, b->force_index_velocity(0, 0)) = 1.0;
  const MassMatrixModel model(ModelKind::kSindy, b, mass, fit);
  const auto [lo, hi] = model.DetRange();
  CHECK(lo > 0.5);
  CHECK(hi < 2.0);

  for (int trial = 0; trial < 20; ++trial) {
    CAPTURE(trial);
    Eigen::VectorXd x(8), u(1);
    const double t1 = rng.Uniform(-M_PI, M_PI), t2 = rng.Uniform(-M_PI, M_PI);
    x << rng.Uniform(-1, 1), std::cos(t1), std::sin(t1), std::cos(t2), std::sin(t2),
        rng.Uniform(-2, 2), rng.Uniform(-3, 3), rng.Uniform(-3, 3);
    u << rng.Uniform(-5, 5);
    // Derivative against an independent dense solve.
    Eigen::MatrixXd xdot;
    ModelScratch scratch;
    model.Derivative(x.transpose(), u.transpose(), 0.0, &xdot, &scratch);
    Eigen::VectorXd z(9);
    z << x, u;
    const Eigen::VectorXd phi = b->trig().EvaluatePoint(z), psi = b->force().EvaluatePoint(z);
    Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
    for (int i = 0; i < nv; ++i) {
      for (int j = 0; j < nv; ++j) {
        if (j != i) m(i, j) = mass.row(i).segment(j * k, k).dot(phi);
      }
    }
    const Eigen::Vector3d wdot = m.inverse() * (fit.coefficients.bottomRows(3) * psi);
    CHECK((xdot.row(0).tail(3).transpose() - wdot).norm() < 1e-12 * (1 + wdot.norm()));
    CHECK(xdot(0, 0) == x(5));
    CHECK(xdot(0, 1) == Approx(-x(2) * x(6)));
    CHECK(xdot(0, 4) == Approx(x(3) * x(7)));

    Eigen::MatrixXd a, bb;
    model.Jacobian(x, u, 0.0, &a, &bb);
    Eigen::MatrixXd jac(8, 9);
    jac << a, bb;
    // Richardson-extrapolated central differences of Derivative.
    Eigen::MatrixXd num(8, 9);
    for (int v = 0; v < 9; ++v) {
      const auto central = [&](double h) {
        Eigen::VectorXd zp = z, zm = z;
        zp(v) += h;
        zm(v) -= h;
        Eigen::MatrixXd fp, fm;
        model.Derivative(zp.head(8).transpose(), zp.tail(1).transpose(), 0.0, &fp, &scratch);
        model.Derivative(zm.head(8).transpose(), zm.tail(1).transpose(), 0.0, &fm, &scratch);
        return Eigen::VectorXd((fp - fm).transpose() / (zp(v) - zm(v)));
      };
      const double h = 1e-3 * std::max(1.0, std::abs(z(v)));
      num.col(v) = (4.0 * central(0.5 * h) - central(h)) / 3.0;
    }
    const double mismatch = ((jac - num).array().abs() / num.array().abs().max(0.01)).maxCoeff();
    CHECK(mismatch < 1e-7);
  }
}

TEST_CASE("the det-M guard refuses a mass matrix that is singular on the torus", "[mass_matrix]") {
  // M = [[1, c], [c, 1]]: det = sin²θ, zero at θ = 0 and π. The data avoid |c| > 0.9, where the
  // accelerations are finite; the fit finds this M exactly, and the guard sees its zeros.
  const MassMatrixBasisPtr b = CartpoleBasis();
  Rng rng(5);
  const int n = 300;
  Eigen::MatrixXd x(n, 5), u(n, 1), y = Eigen::MatrixXd::Zero(n, 5);
  for (int i = 0; i < n; ++i) {
    double th = 0;
    do {
      th = rng.Uniform(-M_PI, M_PI);
    } while (std::abs(std::cos(th)) > 0.9);
    const double c = std::cos(th), s = std::sin(th), v = rng.Uniform(-2, 2), w = rng.Uniform(-3, 3);
    x.row(i) << 0.0, v, c, s, w;
    u(i, 0) = rng.Uniform(-5, 5);
    Eigen::Matrix2d m;
    m << 1.0, c, c, 1.0;
    const Eigen::Vector2d a = m.inverse() * Eigen::Vector2d(u(i, 0), -9.0 * s);
    y(i, 1) = a(0);
    y(i, 4) = a(1);
  }
  MassMatrixFitOptions o;
  o.stlsq.threshold = 0.01;
  o.stlsq.alpha = 1e-8;
  try {
    FitMassMatrix(b, x, u, y, Eigen::VectorXd(), o);
    FAIL("the guard let a singular mass matrix through");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kNotReady);
    CHECK_THAT(e.what(), Catch::Contains("near singular"));
  }
  // The same data with M's coupling halved is not singular: the guard passes that model.
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix2d m;
    m << 1.0, 0.5 * x(i, 2), 0.5 * x(i, 2), 1.0;
    const Eigen::Vector2d a = m.inverse() * Eigen::Vector2d(u(i, 0), -9.0 * x(i, 3));
    y(i, 1) = a(0);
    y(i, 4) = a(1);
  }
  const auto ok = FitMassMatrix(b, x, u, y, Eigen::VectorXd(), o);
  const auto [lo, hi] = ok->DetRange();
  CHECK(lo == Approx(0.75).epsilon(1e-6));
  CHECK(hi == Approx(1.0).epsilon(1e-6));
}

// Exact Euler transitions of M = [[1, a·c], [a·c, 1]]·ẇ = (u, −9 s), |cos θ| ≤ 0.9.
std::vector<Transition> CoupledTransitions(double a, int n, uint64_t seed) {
  Rng rng(seed);
  std::vector<Transition> out;
  while (static_cast<int>(out.size()) < n) {
    const double th = rng.Uniform(-M_PI, M_PI), c = std::cos(th), s = std::sin(th);
    if (std::abs(c) > 0.9) continue;
    const double v = rng.Uniform(-2, 2), w = rng.Uniform(-2, 2), u = rng.Uniform(-5, 5);
    const double det = 1 - a * a * c * c;
    Eigen::VectorXd f(5);
    f << v, (u + a * c * 9 * s) / det, -s * w, c * w, (-9 * s - a * c * u) / det;
    Transition t;
    t.x = (Eigen::VectorXd(5) << 0, v, c, s, w).finished();
    t.u = Eigen::VectorXd::Constant(1, u);
    t.x_next = t.x + 0.05 * f;
    out.push_back(t);
  }
  return out;
}

SessionConfig CoupledConfig() {
  SessionConfig c;
  c.state_names = {"x", "x_dot", "cos_th", "sin_th", "thdot"};
  c.action_names = {"u"};
  c.u_low = Eigen::VectorXd::Constant(1, -5);
  c.u_high = Eigen::VectorXd::Constant(1, 5);
  c.angles = {AnglePair{2, 3}};
  c.model.form = ModelForm::kMassMatrix;
  c.model.mechanics.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{2, 3}}};
  c.model.mechanics.velocities = {1, 4};
  c.model.stlsq.threshold = 0.01;
  c.model.stlsq.alpha = 1e-8;
  c.refit = RefitOptions{100, 100, 100, std::nullopt};
  CostTerm effort;
  effort.kind = CostTerm::Kind::kAction;
  effort.weight = 1.0;
  c.cost = Cost({effort});
  return c;
}

TEST_CASE("an automatic refit the guard refuses keeps the previous model", "[mass_matrix]") {
  Session session("s", CoupledConfig(), 0.0);
  PushResult r = session.AddTransitions(CoupledTransitions(0.5, 100, 1), std::vector<bool>(100));
  CHECK(r.refit);
  CHECK(r.refit_refused.empty());
  REQUIRE(session.model_version() == 1);
  r = session.AddTransitions(CoupledTransitions(1.0, 100, 2), std::vector<bool>(100));
  CHECK_FALSE(r.refit);
  CHECK_THAT(r.refit_refused, Catch::Contains("near singular"));
  CHECK(r.accepted == 100);
  CHECK(session.model_version() == 1);
  CHECK(session.buffer_size() == 200);
  // Asked for, the same fit is a not-ready error.
  try {
    session.Refit(100);
    FAIL("refit was not refused");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kNotReady);
  }
}

TEST_CASE("mass-matrix configurations are validated", "[mass_matrix]") {
  SessionConfig c = CoupledConfig();
  CHECK_FALSE(c.Validate());
  c.model.mechanics.velocities = {1, 1};
  REQUIRE(c.Validate());
  CHECK(c.Validate()->field == "model.mechanics.velocities[1]");
  c = CoupledConfig();
  c.model.ensemble.emplace();
  CHECK_FALSE(c.Validate());
  c.model.ensemble->library_ensemble = true;
  REQUIRE(c.Validate());
  CHECK(c.Validate()->field == "model.ensemble.library_ensemble");
  c = CoupledConfig();
  c.model.mechanics.coordinates.pop_back();
  c.model.mechanics.velocities.pop_back();
  REQUIRE(c.Validate());
  CHECK_THAT(c.Validate()->Sentence(), Catch::Contains("leaves state cos_th out"));
  c = CoupledConfig();
  c.model.derivative = DerivativeTarget::kDiscrete;
  REQUIRE(c.Validate());
  CHECK(c.Validate()->field == "model.derivative");
  CHECK(CoupledConfig().library_features() == 40);
  // A session of an unchecked configuration refuses it rather than index out of range.
  c = CoupledConfig();
  c.model.mechanics.velocities = {1, 9};
  CHECK_THROWS_AS(Session("s", c, 0.0), FieldError);
}

}  // namespace
}  // namespace sindyrl
