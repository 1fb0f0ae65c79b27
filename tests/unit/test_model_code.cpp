// The code export of mass-matrix models (common/export/model_code.hpp): the generated C is
// compiled with the system cc (-std=c99 -Wall -Wextra -Werror) and the generated NumPy run
// with /usr/bin/python3, both at random points, against MassMatrixModel::Derivative and
// ::Jacobian themselves; the LaTeX's implicit rows by their text. Models: the cart-pole fitted
// by sindy on its exact accelerations (six terms, an ensemble of them too), by ls on the same
// (every term of both libraries nonzero), and a random three-velocity model (two angles).
// The daemon's route is tests/integration/test_model_code.cpp.

#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/random.hpp"
#include "export/model_code.hpp"
#include "mechanics/mass_matrix_fit.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;
using nlohmann::json;

struct TempDir {
  std::string path;
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "sindyrl-code-XXXXXX").string();
    REQUIRE(mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

void Write(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  REQUIRE(out.good());
}

int Run(const std::string& command, std::string* output) {
  output->clear();
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  REQUIRE(pipe != nullptr);
  char buf[4096];
  size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) output->append(buf, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The exported functions at n points: f (n × nx), and per point dfdx (nx × nx), dfdu (nx × nu).
struct Evaluated {
  Eigen::MatrixXd f;
  std::vector<Eigen::MatrixXd> a, b;
};

// One output line or row: nx values of f, then dfdx and dfdu row-major.
void Append(const std::vector<double>& v, int nx, int nu, Eigen::Index row, Evaluated* out) {
  REQUIRE(v.size() == static_cast<size_t>(nx + nx * nx + nx * nu));
  Eigen::MatrixXd a(nx, nx), b(nx, nu);
  for (int i = 0; i < nx; ++i) {
    out->f(row, i) = v[static_cast<size_t>(i)];
    for (int j = 0; j < nx; ++j) a(i, j) = v[static_cast<size_t>(nx + i * nx + j)];
    for (int j = 0; j < nu; ++j) b(i, j) = v[static_cast<size_t>(nx + nx * nx + i * nu + j)];
  }
  out->a.push_back(a);
  out->b.push_back(b);
}

Evaluated RunC(const std::string& code, const Eigen::MatrixXd& x, const Eigen::MatrixXd& u) {
  const int nx = static_cast<int>(x.cols()), nu = static_cast<int>(u.cols());
  TempDir dir;
  Write(dir.path + "/model.c", code);
  Write(dir.path + "/main.c", R"(#include <stdio.h>
void f(const double* x, const double* u, double t, double* xdot);
void jacobian(const double* x, const double* u, double t, double* dfdx, double* dfdu);
int main(void) {
  double x[NX], u[NU], xdot[NX], dfdx[NX * NX], dfdu[NX * NU];
  int i;
  for (;;) {
    for (i = 0; i < NX; ++i) {
      if (scanf("%lf", &x[i]) != 1) return 0;
    }
    for (i = 0; i < NU; ++i) {
      if (scanf("%lf", &u[i]) != 1) return 1;
    }
    f(x, u, 0.0, xdot);
    jacobian(x, u, 0.0, dfdx, dfdu);
    for (i = 0; i < NX; ++i) printf("%.17g ", xdot[i]);
    for (i = 0; i < NX * NX; ++i) printf("%.17g ", dfdx[i]);
    for (i = 0; i < NX * NU; ++i) printf("%.17g ", dfdu[i]);
    printf("\n");
  }
}
)");
  std::ostringstream points;
  points.precision(17);
  for (Eigen::Index r = 0; r < x.rows(); ++r) points << x.row(r) << " " << u.row(r) << "\n";
  Write(dir.path + "/points.txt", points.str());
  std::string out;
  const int built = Run("cc -std=c99 -Wall -Wextra -Wpedantic -Werror -DNX=" + std::to_string(nx) +
                            " -DNU=" + std::to_string(nu) + " -o '" + dir.path + "/model' '" +
                            dir.path + "/model.c' '" + dir.path + "/main.c' -lm",
                        &out);
  INFO(code << out);
  REQUIRE(built == 0);
  REQUIRE(Run("'" + dir.path + "/model' < '" + dir.path + "/points.txt'", &out) == 0);
  Evaluated e{Eigen::MatrixXd(x.rows(), nx), {}, {}};
  std::istringstream lines(out);
  Eigen::Index row = 0;
  for (std::string line; std::getline(lines, line); ++row) {
    REQUIRE(row < x.rows());
    std::vector<double> v;
    std::istringstream in(line);
    for (std::string s; in >> s;) v.push_back(std::stod(s));
    Append(v, nx, nu, row, &e);
  }
  REQUIRE(row == x.rows());
  return e;
}

// All points in one vectorised call of each function, and the first alone as a 1-D row.
Evaluated RunPython(const std::string& code, const Eigen::MatrixXd& x, const Eigen::MatrixXd& u) {
  const int nx = static_cast<int>(x.cols()), nu = static_cast<int>(u.cols());
  TempDir dir;
  Write(dir.path + "/exported.py", code);
  json jx = json::array(), ju = json::array();
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    jx.push_back(std::vector<double>(x.row(r).begin(), x.row(r).end()));
    ju.push_back(std::vector<double>(u.row(r).begin(), u.row(r).end()));
  }
  Write(dir.path + "/points.json", json({{"x", jx}, {"u", ju}}).dump());
  Write(dir.path + "/driver.py", R"(import json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import exported
p = json.load(open(sys.argv[1] + "/points.json"))
x, u = np.array(p["x"]), np.array(p["u"])
n, nx, nu = x.shape[0], x.shape[1], u.shape[1]
f = exported.f(x, u, 0.0)
dfdx, dfdu = exported.jacobian(x, u, 0.0)
assert f.shape == (n, nx) and dfdx.shape == (n, nx, nx) and dfdu.shape == (n, nx, nu)
one, (a, b) = exported.f(x[0], u[0]), exported.jacobian(x[0], u[0])
assert one.shape == (nx,) and np.allclose(one, f[0], rtol=1e-14, atol=0)
assert a.shape == (nx, nx) and np.allclose(a, dfdx[0], rtol=1e-14, atol=0)
print(json.dumps(np.hstack([f, dfdx.reshape(n, -1), dfdu.reshape(n, -1)]).tolist()))
)");
  std::string out;
  const int status = Run("/usr/bin/python3 '" + dir.path + "/driver.py' '" + dir.path + "'", &out);
  INFO(code << out);
  REQUIRE(status == 0);
  const json rows = json::parse(out);
  REQUIRE(rows.size() == static_cast<size_t>(x.rows()));
  Evaluated e{Eigen::MatrixXd(x.rows(), nx), {}, {}};
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    Append(rows[static_cast<size_t>(r)].get<std::vector<double>>(), nx, nu, r, &e);
  }
  return e;
}

// f and both Jacobians against the model's own, each entry to 1e-9 of max(1, |entry|).
void CheckAgainstModel(const Evaluated& got, const MassMatrixModel& model, const Eigen::MatrixXd& x,
                       const Eigen::MatrixXd& u) {
  ModelScratch scratch;
  Eigen::MatrixXd want;
  model.Derivative(x, u, 0.0, &want, &scratch);
  const double worst_f = test::MaxScaledDiff(got.f, want);
  double worst_j = 0.0;
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    Eigen::MatrixXd a, b;
    model.Jacobian(x.row(r).transpose(), u.row(r).transpose(), 0.0, &a, &b);
    const size_t k = static_cast<size_t>(r);
    worst_j =
        std::max({worst_j, test::MaxScaledDiff(got.a[k], a), test::MaxScaledDiff(got.b[k], b)});
  }
  CAPTURE(worst_f, worst_j);
  CHECK(worst_f <= 1e-9);
  CHECK(worst_j <= 1e-9);
}

void CheckExports(const MassMatrixModel& model, const Eigen::MatrixXd& x, const Eigen::MatrixXd& u,
                  const ModelCodeInfo& info = {}) {
  {
    INFO("C");
    CheckAgainstModel(RunC(ExportModelCode(model, info, CodeLanguage::kC), x, u), model, x, u);
  }
  INFO("Python");
  CheckAgainstModel(RunPython(ExportModelCode(model, info, CodeLanguage::kPython), x, u), model, x,
                    u);
}

// Cart-pole: x, x_dot, cos_th, sin_th, thdot; u.
MassMatrixBasisPtr CartpoleBasis() {
  Mechanics m;
  m.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{2, 3}}};
  m.velocities = {1, 4};
  return std::make_shared<const MassMatrixBasis>(
      m, Names{"x", "x_dot", "cos_th", "sin_th", "thdot"}, Names{"u"});
}

struct Data {
  Eigen::MatrixXd x, u, y;
};

// States on the circle and their exact accelerations from the cart-pole's M(q)·ẇ = r:
// ẍ + 0.125 c·θ̈ = u − 0.1 ẋ + 0.125 s·θ̇², θ̈ + 3 c·ẍ = −29.46 s.
Data CartpoleData(int n, uint64_t seed) {
  Rng rng(seed);
  Data d{Eigen::MatrixXd(n, 5), Eigen::MatrixXd(n, 1), Eigen::MatrixXd::Zero(n, 5)};
  for (int i = 0; i < n; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI), v = rng.Uniform(-2, 2), w = rng.Uniform(-6, 6);
    const double u = rng.Uniform(-10, 10), c = std::cos(th), s = std::sin(th);
    d.x.row(i) << rng.Uniform(-1, 1), v, c, s, w;
    d.u(i, 0) = u;
    Eigen::Matrix2d m;
    m << 1.0, 0.125 * c, 3.0 * c, 1.0;
    const Eigen::Vector2d a =
        m.partialPivLu().solve(Eigen::Vector2d(u - 0.1 * v + 0.125 * s * w * w, -29.46 * s));
    d.y(i, 1) = a(0);
    d.y(i, 4) = a(1);
  }
  return d;
}

// The line of text that starts with `start` ("" when none does).
std::string Line(const std::string& text, const std::string& start) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(start, 0) == 0) return line;
  }
  return "";
}

MassMatrixFitOptions SindyOptions() {
  MassMatrixFitOptions o;
  o.stlsq.threshold = 0.01;
  o.stlsq.alpha = 1e-5;
  return o;
}

}  // namespace

TEST_CASE("mass-matrix code: the cart-pole's C and NumPy are its Derivative and Jacobian",
          "[code][mass_matrix]") {
  const Data d = CartpoleData(400, 7);
  const Data at = CartpoleData(40, 11);  // other points than the fit's
  SECTION("sindy: six terms") {
    const auto model =
        FitMassMatrix(CartpoleBasis(), d.x, d.u, d.y, Eigen::VectorXd(), SindyOptions());
    REQUIRE(model->fit().nonzero == 6);
    ModelCodeInfo info;
    info.version = 7;
    const std::string c = ExportModelCode(*model, info, CodeLanguage::kC);
    INFO(c);
    CHECK(c.rfind("/*\n * sindyrld model version 7, kind sindy, continuous: dx/dt = f(x, u)\n",
                  0) == 0);
    CHECK(c.find(" * 6 nonzero terms of 80 (M: 2 of 10, r: 4 of 70); t is unused\n") !=
          std::string::npos);
    CHECK(c.find(" * velocities (2): x_dot, thdot\n") != std::string::npos);
    CHECK(c.find("row-major 5 x 5") != std::string::npos);
    CHECK(c.find("ensemble") == std::string::npos);
    // Only the nonzero terms: M's one coupling per row (a·cos_th), r's u, x_dot, sin_th
    // thdot^2 and sin_th.
    CHECK(Line(c, "  m[1] = ").find(" * x[2];  /* M[x_dot][thdot] */") != std::string::npos);
    CHECK(Line(c, "  m[2] = ").find(" * x[2];  /* M[thdot][x_dot] */") != std::string::npos);
    CHECK(Line(c, "  r[1] = ").find(" * x[3];  /* thdot */") != std::string::npos);
    CHECK(Line(c, "  r[0] = ").find(" * x[3] * x[4] * x[4];") != std::string::npos);
    for (const char* start : {"  m[1] = ", "  m[2] = ", "  r[1] = "}) {
      CHECK(Line(c, start).find(" + ") == std::string::npos);
    }
    CheckExports(*model, at.x, at.u, info);
  }
  SECTION("ls: every term of both libraries") {
    MassMatrixFitOptions o;
    o.kind = ModelKind::kLs;
    o.ridge.alpha = 1e-10;
    const auto model = FitMassMatrix(CartpoleBasis(), d.x, d.u, d.y, Eigen::VectorXd(), o);
    CHECK(model->fit().nonzero == 80);
    CheckExports(*model, at.x, at.u);
  }
  SECTION("an ensemble serves its aggregate and says so") {
    EnsembleOptions e;
    e.n_models = 5;
    Rng rng(3);
    std::vector<std::vector<int64_t>> rows;
    for (int m = 0; m < e.n_models; ++m) rows.push_back(DrawMemberRows(e, 400, &rng));
    // A quarter of the accelerations 1 % off: the members (bagged rows) differ.
    Data other = d;
    other.y.topRows(100) *= 1.01;
    const auto model =
        FitMassMatrixEnsemble(CartpoleBasis(), other.x, other.u, other.y, Eigen::VectorXd(),
                              SindyOptions(), rows, EnsembleAggregate::kMedian);
    REQUIRE(model->ensemble_size() == 5);
    ModelCodeInfo info;
    info.aggregate = "median";
    for (CodeLanguage lang : {CodeLanguage::kC, CodeLanguage::kPython, CodeLanguage::kLatex}) {
      CHECK(ExportModelCode(*model, info, lang)
                .find("ensemble of 5 members: the served (median) coefficients\n") !=
            std::string::npos);
    }
    CheckExports(*model, at.x, at.u, info);
  }
}

TEST_CASE("mass-matrix code: three velocities, two angles, every term kind",
          "[code][mass_matrix]") {
  // Cart with two poles: x, c1, s1, c2, s2, v, w1, w2; u. A random model with half of A and
  // Ξ zero: off-diagonal |M_ij| ≤ 13 · 0.03, so M is diagonally dominant at every point.
  Mechanics mech;
  mech.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{1, 2}},
                      Coordinate{-1, AnglePair{3, 4}}};
  mech.velocities = {5, 6, 7};
  const auto basis = std::make_shared<const MassMatrixBasis>(
      mech, Names{"x", "c1", "s1", "c2", "s2", "v", "w1", "w2"}, Names{"u"});
  const int nv = 3, k = basis->trig_size();
  Rng rng(5);
  auto sparse = [&](double scale) {
    return rng.Uniform(0, 1) < 0.5 ? 0.0 : rng.Uniform(-scale, scale);
  };
  Eigen::MatrixXd mass = Eigen::MatrixXd::Zero(nv, nv * k);
  for (int i = 0; i < nv; ++i) {
    for (int c = 0; c < nv * k; ++c) {
      if (c / k != i) mass(i, c) = sparse(0.03);
    }
  }
  FitResult fit;
  fit.coefficients = Eigen::MatrixXd::Zero(8, basis->force_size());
  for (int i = 0; i < nv; ++i) {
    for (int c = 0; c < basis->force_size(); ++c)
      fit.coefficients(basis->velocity(i), c) = sparse(1.0);
  }
  const MassMatrixModel model(ModelKind::kSindy, basis, mass, fit);
  Eigen::MatrixXd x(30, 8), u(30, 1);
  for (int r = 0; r < 30; ++r) {
    const double t1 = rng.Uniform(-M_PI, M_PI), t2 = rng.Uniform(-M_PI, M_PI);
    x.row(r) << rng.Uniform(-1, 1), std::cos(t1), std::sin(t1), std::cos(t2), std::sin(t2),
        rng.Uniform(-2, 2), rng.Uniform(-3, 3), rng.Uniform(-3, 3);
    u(r, 0) = rng.Uniform(-5, 5);
  }
  CheckExports(model, x, u);
}

TEST_CASE("mass-matrix code: LaTeX writes the velocity rows implicitly", "[code][mass_matrix]") {
  const Data d = CartpoleData(400, 7);
  const auto model =
      FitMassMatrix(CartpoleBasis(), d.x, d.u, d.y, Eigen::VectorXd(), SindyOptions());
  ModelCodeInfo info;
  info.version = 3;
  const std::string tex = ExportModelCode(*model, info, CodeLanguage::kLatex);
  INFO(tex);
  CHECK(tex.rfind("% sindyrld model version 3, kind sindy, continuous: dx/dt = f(x, u)\n", 0) == 0);
  const std::string body = tex.substr(tex.find("\\begin{aligned}\n"));
  CHECK(body ==
        "\\begin{aligned}\n"
        "\\dot{\\mathrm{x}} &= \\mathrm{x\\_dot} \\\\\n"
        "\\dot{\\mathrm{x\\_dot}} + 0.125\\,\\mathrm{cos\\_th}\\,\\dot{\\mathrm{thdot}} &= "
        "1\\,\\mathrm{u} - 0.1\\,\\mathrm{x\\_dot} + "
        "0.125\\,\\mathrm{sin\\_th}\\,{\\mathrm{thdot}}^{2} \\\\\n"
        "\\dot{\\mathrm{cos\\_th}} &= -\\mathrm{sin\\_th}\\,\\mathrm{thdot} \\\\\n"
        "\\dot{\\mathrm{sin\\_th}} &= \\mathrm{cos\\_th}\\,\\mathrm{thdot} \\\\\n"
        "\\dot{\\mathrm{thdot}} + 3\\,\\mathrm{cos\\_th}\\,\\dot{\\mathrm{x\\_dot}} &= "
        "-29.46\\,\\mathrm{sin\\_th}\n"
        "\\end{aligned}\n");
}

}  // namespace sindyrl
