// GET /v1/sessions/{id}/model/code on a real daemon: the generated C is compiled with
// `cc -std=c99 -Wall -Werror` and run, the generated Python is run with /usr/bin/python3 and
// NumPy, both on random points, against the daemon's own coefficients (GET .../model) and its
// predict; their Jacobians against central differences of the exported f. A mass-matrix
// cart-pole (fitted on true transitions, alone and as an ensemble) against the daemon's own
// f (predict's Euler step) and exact Jacobians (linearize).

#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "cartpole.hpp"
#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

constexpr int kNx = 3, kNu = 1, kNv = kNx + kNu;

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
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

void Write(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  REQUIRE(out.good());
}

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// One variable of every term kind: monomials and powers, sin/cos, products mixing them, a
// variable inside sin and as a power in one term (sin(th) th).
json Config(const std::string& derivative, bool ensemble) {
  json c = {
      {"name", "code-export"},
      {"state_names", {"p", "v", "th"}},
      {"action_names", {"u"}},
      {"dt", 0.05},
      {"action_bounds", {{"low", {-2}}, {"high", {2}}}},
      {"model",
       {{"kind", "sindy"},
        {"derivative", derivative},
        {"library",
         {{"polynomial_degree", 2},
          {"terms",
           {"sin(th)", "cos(th)", "sin(th)*v^2", "cos(th)*sin(th)*u", "th^3*cos(p)",
            "sin(th)*th"}}}},
        {"optimizer", {{"threshold", 0.05}, {"alpha", 1e-9}}}}},
      {"refit", {{"every", 0}, {"window", 0}, {"min_samples", 0}}},
      {"planner", {{"kind", "random_shooting"}, {"horizon", 5}, {"population", 16}, {"seed", 1}}},
      {"cost", {{"terms", {{{"state", "p"}, {"target", 0.0}, {"weight", 1.0}}}}}},
  };
  if (ensemble) c["model"]["ensemble"] = {{"n_models", 5}, {"seed", 2}};
  return c;
}

// The sparse truth the fits recover: every kind of term with a nonzero coefficient.
std::vector<double> Truth(const std::vector<double>& z) {
  const double p = z[0], v = z[1], th = z[2], u = z[3];
  return {0.25 + v + 0.5 * std::sin(th) * th,
          -2.0 * p - 0.3 * v + u + 0.7 * std::sin(th) * v * v - 0.4 * th * th * th * std::cos(p),
          1.5 * std::cos(th) * std::sin(th) * u + 0.8 * std::cos(th) - 0.2 * p * v + 0.6 * th * th};
}

struct Lcg {
  uint64_t s;
  double Uniform(double lo, double hi) {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * (static_cast<double>(s >> 11) * 0x1.0p-53);
  }
};

std::vector<std::vector<double>> Points(int n, uint64_t seed) {
  Lcg g{seed};
  std::vector<std::vector<double>> out;
  for (int i = 0; i < n; ++i) {
    out.push_back(
        {g.Uniform(-1.5, 1.5), g.Uniform(-1.5, 1.5), g.Uniform(-1.5, 1.5), g.Uniform(-2, 2)});
  }
  return out;
}

// A fitted session: 200 transitions of the truth (continuous: an Euler step; discrete: the
// map x_next = Truth), then a refit.
std::string Fitted(Daemon& d, const std::string& derivative, bool ensemble = false) {
  const std::string id = d.CreateSession(Config(derivative, ensemble));
  json list = json::array();
  for (const auto& z : Points(200, 7)) {
    const std::vector<double> f = Truth(z);
    json next = json::array();
    for (int i = 0; i < kNx; ++i) {
      next.push_back(derivative == "discrete"
                         ? f[static_cast<size_t>(i)]
                         : z[static_cast<size_t>(i)] + 0.05 * f[static_cast<size_t>(i)]);
    }
    list.push_back({{"x", {z[0], z[1], z[2]}}, {"u", {z[3]}}, {"x_next", next}});
  }
  REQUIRE(d.Post(S(id, "/transitions"), {{"transitions", list}}).status == 200);
  const Reply r = d.Post(S(id, "/refit"), json::object());
  INFO(r.text);
  REQUIRE(r.status == 200);
  return id;
}

// A feature's value from its response name ("1", "p v", "th^3 cos(p)", "sin(th) th"): the
// test's own reading of the names, independent of the daemon's and the generator's.
double Feature(const std::string& name, const std::vector<double>& z) {
  if (name == "1") return 1.0;
  auto var = [&](const std::string& n) {
    const std::vector<std::string> names = {"p", "v", "th", "u"};
    for (size_t i = 0; i < names.size(); ++i) {
      if (names[i] == n) return z[i];
    }
    FAIL("unknown variable " << n);
    return 0.0;
  };
  double value = 1.0;
  std::istringstream in(name);
  for (std::string f; in >> f;) {
    if (f.rfind("sin(", 0) == 0) {
      value *= std::sin(var(f.substr(4, f.size() - 5)));
    } else if (f.rfind("cos(", 0) == 0) {
      value *= std::cos(var(f.substr(4, f.size() - 5)));
    } else if (const size_t caret = f.find('^'); caret != std::string::npos) {
      value *= std::pow(var(f.substr(0, caret)), std::stoi(f.substr(caret + 1)));
    } else {
      value *= var(f);
    }
  }
  return value;
}

// f from the daemon's coefficients, and Σ|ξ·θ| (the scale rounding errors are relative to).
std::pair<std::vector<double>, std::vector<double>> FromModel(const json& model,
                                                              const std::vector<double>& z) {
  std::vector<double> f(kNx, 0.0), scale(kNx, 0.0);
  for (int i = 0; i < kNx; ++i) {
    for (size_t j = 0; j < model["features"].size(); ++j) {
      const double term = model["coefficients"][i][j].get<double>() *
                          Feature(model["features"][j].get<std::string>(), z);
      f[static_cast<size_t>(i)] += term;
      scale[static_cast<size_t>(i)] += std::abs(term);
    }
  }
  return {f, scale};
}

// Per point: f (nx), dfdx (nx·nx, row-major), dfdu (nx·nu).
struct Evaluated {
  std::vector<double> f, dfdx, dfdu;
};

std::vector<double> Numbers(const std::string& line) {
  std::vector<double> out;
  std::istringstream in(line);
  for (std::string s; in >> s;) out.push_back(std::stod(s));
  return out;
}

// Compiles the exported C with a driver and evaluates it at the points (z = x then u).
std::vector<Evaluated> RunC(const std::string& code, const std::vector<std::vector<double>>& pts,
                            int nx = kNx, int nu = kNu) {
  const std::string dir = MakeTempDir();
  Write(dir + "/model.c", code);
  Write(dir + "/main.c", R"(#include <stdio.h>
void f(const double* x, const double* u, double t, double* xdot);
void jacobian(const double* x, const double* u, double t, double* dfdx, double* dfdu);
int main(void) {
  double z[NX + NU], xdot[NX], dfdx[NX * NX], dfdu[NX * NU];
  int i;
  for (;;) {
    for (i = 0; i < NX + NU; ++i) {
      if (scanf("%lf", &z[i]) != 1) return i == 0 ? 0 : 1;
    }
    f(z, z + NX, 0.0, xdot);
    jacobian(z, z + NX, 0.0, dfdx, dfdu);
    for (i = 0; i < NX; ++i) printf("%.17g ", xdot[i]);
    for (i = 0; i < NX * NX; ++i) printf("%.17g ", dfdx[i]);
    for (i = 0; i < NX * NU; ++i) printf("%.17g ", dfdu[i]);
    printf("\n");
  }
}
)");
  std::string input;
  for (const auto& z : pts) {
    for (double v : z) input += Num(v) + " ";
    input += "\n";
  }
  Write(dir + "/points.txt", input);
  std::string out;
  const int built = Run("cc -std=c99 -Wall -Wextra -Werror -DNX=" + std::to_string(nx) +
                            " -DNU=" + std::to_string(nu) + " -o '" + dir + "/model' '" + dir +
                            "/model.c' '" + dir + "/main.c' -lm",
                        &out);
  INFO(code << out);
  REQUIRE(built == 0);
  REQUIRE(Run("'" + dir + "/model' < '" + dir + "/points.txt'", &out) == 0);
  RemoveDir(dir);
  const size_t f_end = static_cast<size_t>(nx), a_end = f_end + static_cast<size_t>(nx * nx);
  std::vector<Evaluated> result;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    const std::vector<double> v = Numbers(line);
    REQUIRE(v.size() == a_end + static_cast<size_t>(nx * nu));
    result.push_back({{v.begin(), v.begin() + f_end},
                      {v.begin() + f_end, v.begin() + a_end},
                      {v.begin() + a_end, v.end()}});
  }
  REQUIRE(result.size() == pts.size());
  return result;
}

// Imports the exported Python and evaluates it at all points in one vectorised call (and the
// first point alone as a 1-D row).
std::vector<Evaluated> RunPython(const std::string& code,
                                 const std::vector<std::vector<double>>& pts, int nx = kNx) {
  const std::string dir = MakeTempDir();
  Write(dir + "/exported.py", code);
  json x = json::array(), u = json::array();
  for (const auto& z : pts) {
    x.push_back(std::vector<double>(z.begin(), z.begin() + nx));
    u.push_back(std::vector<double>(z.begin() + nx, z.end()));
  }
  Write(dir + "/points.json", json({{"x", x}, {"u", u}}).dump());
  Write(dir + "/driver.py", R"(import json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import exported
p = json.load(open(sys.argv[1] + "/points.json"))
x, u = np.array(p["x"]), np.array(p["u"])
n, nx, nu = x.shape[0], x.shape[1], u.shape[1]
f = exported.f(x, u, 0.0)
dfdx, dfdu = exported.jacobian(x, u, 0.0)
one = exported.f(x[0], u[0])
assert f.shape == (n, nx) and dfdx.shape == (n, nx, nx) and dfdu.shape == (n, nx, nu)
assert one.shape == (nx,) and np.allclose(one, f[0], rtol=1e-14, atol=0)
print(json.dumps({"f": f.tolist(), "dfdx": dfdx.reshape(n, -1).tolist(),
                  "dfdu": dfdu.reshape(n, -1).tolist()}))
)");
  std::string out;
  const int status = Run("/usr/bin/python3 '" + dir + "/driver.py' '" + dir + "'", &out);
  RemoveDir(dir);
  INFO(code << out);
  REQUIRE(status == 0);
  const json r = json::parse(out);
  std::vector<Evaluated> result;
  for (size_t k = 0; k < pts.size(); ++k) {
    result.push_back({r["f"][k].get<std::vector<double>>(), r["dfdx"][k].get<std::vector<double>>(),
                      r["dfdu"][k].get<std::vector<double>>()});
  }
  return result;
}

// The points, then each point with z_v moved by ±h, for central differences.
constexpr double kH = 1e-6;
std::vector<std::vector<double>> WithNeighbours(const std::vector<std::vector<double>>& pts) {
  std::vector<std::vector<double>> out = pts;
  for (const auto& z : pts) {
    for (int v = 0; v < kNv; ++v) {
      for (double s : {1.0, -1.0}) {
        std::vector<double> y = z;
        y[static_cast<size_t>(v)] += s * kH;
        out.push_back(y);
      }
    }
  }
  return out;
}

// f against the daemon's coefficients to 1e-12 of Σ|ξ·θ|, the Jacobians against central
// differences of the same exported f; got is evaluated at WithNeighbours(pts).
void CheckExport(const std::vector<Evaluated>& got, const json& model,
                 const std::vector<std::vector<double>>& pts) {
  REQUIRE(got.size() == pts.size() * (1 + 2 * kNv));
  double worst_f = 0.0, worst_j = 0.0;
  for (size_t k = 0; k < pts.size(); ++k) {
    const auto [want, scale] = FromModel(model, pts[k]);
    for (int i = 0; i < kNx; ++i) {
      const double err = std::abs(got[k].f[static_cast<size_t>(i)] - want[static_cast<size_t>(i)]) /
                         scale[static_cast<size_t>(i)];
      worst_f = std::max(worst_f, err);
    }
    for (int v = 0; v < kNv; ++v) {
      const Evaluated& plus = got[pts.size() + k * 2 * kNv + static_cast<size_t>(2 * v)];
      const Evaluated& minus = got[pts.size() + k * 2 * kNv + static_cast<size_t>(2 * v + 1)];
      for (int i = 0; i < kNx; ++i) {
        const double fd =
            (plus.f[static_cast<size_t>(i)] - minus.f[static_cast<size_t>(i)]) / (2 * kH);
        const double exact = v < kNx ? got[k].dfdx[static_cast<size_t>(i * kNx + v)]
                                     : got[k].dfdu[static_cast<size_t>(i * kNu + v - kNx)];
        worst_j = std::max(worst_j, std::abs(fd - exact) / (1.0 + std::abs(exact)));
      }
    }
  }
  CAPTURE(worst_f, worst_j);
  CHECK(worst_f <= 1e-12);
  CHECK(worst_j <= 1e-7);  // central differences at h = 1e-6: truncation and rounding ~1e-9
}

int NonzeroOf(const json& model) {
  int n = 0;
  for (const auto& row : model["coefficients"]) {
    for (const auto& c : row) n += c.get<double>() != 0.0;
  }
  return n;
}

// The cart-pole in model.form mass_matrix (as tests/integration/test_mass_matrix.cpp fits
// it), predicting by Euler steps so that predict's first step is x + dt·f.
json MassMatrixConfig(bool ensemble) {
  json c = json::parse(R"({
    "name": "code-export-mm",
    "state_names": ["x", "x_dot", "cos_th", "sin_th", "thdot"],
    "action_names": ["u"], "dt": 0.05,
    "action_bounds": {"low": [-10], "high": [10]},
    "angles": [{"cos": "cos_th", "sin": "sin_th"}],
    "model": {"kind": "sindy", "form": "mass_matrix", "derivative": "midpoint",
              "mechanics": {"coordinates": ["x", {"cos": "cos_th", "sin": "sin_th"}],
                            "velocities": ["x_dot", "thdot"]},
              "optimizer": {"threshold": 0.05, "alpha": 1e-5}},
    "refit": {"every": 0, "window": 0, "min_samples": 10},
    "planner": {"kind": "random_shooting", "horizon": 5, "population": 16, "seed": 1,
                "integrator": "euler"},
    "cost": {"terms": [{"action": "u", "weight": 1.0}]}
  })");
  if (ensemble) c["model"]["ensemble"] = {{"n_models", 5}, {"seed", 2}};
  return c;
}

// Cart-pole points (x, x_dot, cos_th, sin_th, thdot, u), the angle on the circle.
std::vector<std::vector<double>> CartpolePoints(int n, uint64_t seed) {
  Lcg g{seed};
  std::vector<std::vector<double>> out;
  for (int i = 0; i < n; ++i) {
    const double th = g.Uniform(-M_PI, M_PI);
    out.push_back({g.Uniform(-1, 1), g.Uniform(-2, 2), std::cos(th), std::sin(th), g.Uniform(-3, 3),
                   g.Uniform(-10, 10)});
  }
  return out;
}

// Largest |a − b| / max(1, |b|).
double Worst(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    worst = std::max(worst, std::abs(a[i] - b[i]) / std::max(1.0, std::abs(b[i])));
  }
  return worst;
}

std::vector<double> Flat(const json& rows) {
  std::vector<double> out;
  for (const auto& row : rows) {
    for (const auto& v : row) out.push_back(v.get<double>());
  }
  return out;
}

// The daemon's own f and Jacobians at each point: linearize's A and B; f of the coordinate x
// and the velocities from predict's first Euler step (its angle rows are put back on the
// circle, so those are the exact kinematics −sin·thdot and cos·thdot).
std::vector<Evaluated> FromDaemon(Daemon& d, const std::string& id,
                                  const std::vector<std::vector<double>>& pts) {
  std::vector<Evaluated> out;
  for (const auto& z : pts) {
    const json x(std::vector<double>(z.begin(), z.begin() + 5));
    const Reply lin = d.Post(S(id, "/linearize"), {{"x", x}, {"u", {z[5]}}});
    const Reply p = d.Post(S(id, "/predict"), {{"x", x}, {"u", {{z[5]}}}});
    INFO(lin.text << p.text);
    REQUIRE(lin.status == 200);
    REQUIRE(p.status == 200);
    std::vector<double> f(5);
    for (int i : {0, 1, 4}) f[i] = (p.body["states"][1][i].get<double>() - z[i]) / 0.05;
    f[2] = -z[3] * z[4];
    f[3] = z[2] * z[4];
    out.push_back({f, Flat(lin.body["A"]), Flat(lin.body["B"])});
  }
  return out;
}

}  // namespace

TEST_CASE("model/code: C and Python reproduce the model and its exact Jacobians", "[model][code]") {
  Daemon d;
  for (const bool ensemble : {false, true}) {
    CAPTURE(ensemble);
    const std::string id = Fitted(d, "forward", ensemble);
    const Reply model = d.Get(S(id, "/model"));
    REQUIRE(model.status == 200);
    // The fit holds zero and nonzero coefficients: the export keeps only the nonzero.
    const int nonzero = NonzeroOf(model.body);
    CHECK(nonzero >= 12);
    CHECK(nonzero < 3 * static_cast<int>(model.body["features"].size()));
    const auto pts = Points(40, 11);
    const auto all = WithNeighbours(pts);

    const Reply c = d.Get(S(id, "/model/code?lang=c"));
    REQUIRE(c.status == 200);
    CHECK(c.Header("Content-Type").rfind("text/plain", 0) == 0);
    const std::string version = std::to_string(model.body["version"].get<int>());
    CHECK(c.text.rfind("/*\n * sindyrld model version " + version + ", kind sindy, continuous",
                       0) == 0);
    CHECK(c.text.find(std::to_string(nonzero) + " nonzero terms of") != std::string::npos);
    CHECK(c.text.find("row-major 3 x 3") != std::string::npos);
    CHECK((c.text.find("ensemble of 5 members: the served (median) coefficients") !=
           std::string::npos) == ensemble);
    CheckExport(RunC(c.text, all), model.body, pts);

    const Reply py = d.Get(S(id, "/model/code?lang=python"));
    REQUIRE(py.status == 200);
    CHECK(py.text.rfind("# sindyrld model version " + version, 0) == 0);
    CheckExport(RunPython(py.text, all), model.body, pts);
  }
}

TEST_CASE("model/code: a discrete model's f is the next state, as predict has it",
          "[model][code]") {
  Daemon d;
  const std::string id = Fitted(d, "discrete");
  const Reply c = d.Get(S(id, "/model/code?lang=c"));
  REQUIRE(c.status == 200);
  CHECK(c.text.find("discrete: f is the next state") != std::string::npos);
  const auto pts = Points(30, 5);
  const std::vector<Evaluated> got = RunC(c.text, pts);
  double worst = 0.0;
  for (size_t k = 0; k < pts.size(); ++k) {
    const auto& z = pts[k];
    const Reply r = d.Post(S(id, "/predict"), {{"x", {z[0], z[1], z[2]}}, {"u", {{z[3]}}}});
    REQUIRE(r.status == 200);
    for (int i = 0; i < kNx; ++i) {
      const double want = r.body["states"][1][i].get<double>();
      worst = std::max(
          worst, std::abs(got[k].f[static_cast<size_t>(i)] - want) / std::max(1.0, std::abs(want)));
    }
  }
  CAPTURE(worst);
  CHECK(worst <= 1e-12);
  const Reply tex = d.Get(S(id, "/model/code?lang=latex"));
  REQUIRE(tex.status == 200);
  CHECK(tex.text.find("\\mathrm{p}_{k+1} &= ") != std::string::npos);
  CHECK(tex.text.find("\\mathrm{v}_{k}") != std::string::npos);
}

TEST_CASE("model/code: LaTeX has one aligned equation per state with the session's names",
          "[model][code]") {
  Daemon d;
  const std::string id = Fitted(d, "forward");
  const Reply r = d.Get(S(id, "/model/code?lang=latex"));
  REQUIRE(r.status == 200);
  INFO(r.text);
  CHECK(r.text.rfind("% sindyrld model version 1, kind sindy, continuous", 0) == 0);
  CHECK(r.text.find("\\begin{aligned}\n\\dot{\\mathrm{p}} &= 0.25") != std::string::npos);
  CHECK(r.text.find("\\dot{\\mathrm{v}} &= ") != std::string::npos);
  CHECK(r.text.find("\\dot{\\mathrm{th}} &= ") != std::string::npos);
  CHECK(r.text.find("\\sin(\\mathrm{th})\\,\\mathrm{th}") != std::string::npos);
  CHECK(r.text.find("{\\mathrm{th}}^{3}\\,\\cos(\\mathrm{p})") != std::string::npos);
  CHECK(r.text.find("\\end{aligned}\n") != std::string::npos);
}

TEST_CASE("model/code: a mass-matrix model's C and Python are the daemon's f and Jacobians",
          "[model][code][mass_matrix]") {
  Daemon d;
  for (const bool ensemble : {false, true}) {
    CAPTURE(ensemble);
    const std::string id = d.CreateSession(MassMatrixConfig(ensemble));
    REQUIRE(d.Post(S(id, "/transitions"), cartpole::RandomTransitions(400, 0)).status == 200);
    const Reply refit = d.Post(S(id, "/refit"), json::object());
    INFO(refit.text);
    REQUIRE(refit.status == 200);
    const std::string version = std::to_string(refit.body["model"]["version"].get<int>());
    const auto pts = CartpolePoints(20, 13);
    const std::vector<Evaluated> want = FromDaemon(d, id, pts);
    for (const char* lang : {"c", "python"}) {
      CAPTURE(lang);
      const Reply r = d.Get(S(id, std::string("/model/code?lang=") + lang));
      INFO(r.text);
      REQUIRE(r.status == 200);
      CHECK(r.Header("Content-Type").rfind("text/plain", 0) == 0);
      const std::string lead = std::string(lang) == "c" ? "/*\n * " : "# ";
      CHECK(r.text.rfind(lead + "sindyrld model version " + version + ", kind sindy, continuous",
                         0) == 0);
      CHECK(r.text.find("form mass_matrix: M(q) wdot = r(q, w, u)") != std::string::npos);
      CHECK((r.text.find("ensemble of 5 members: the served (median) coefficients") !=
             std::string::npos) == ensemble);
      const std::vector<Evaluated> got =
          std::string(lang) == "c" ? RunC(r.text, pts, 5, 1) : RunPython(r.text, pts, 5);
      double worst_f = 0.0, worst_j = 0.0;
      for (size_t k = 0; k < pts.size(); ++k) {
        worst_f = std::max(worst_f, Worst(got[k].f, want[k].f));
        worst_j =
            std::max({worst_j, Worst(got[k].dfdx, want[k].dfdx), Worst(got[k].dfdu, want[k].dfdu)});
      }
      CAPTURE(worst_f, worst_j);
      CHECK(worst_f <= 1e-9);  // predict's step: x + 0.05·f rounded, ~1e-14 of f
      CHECK(worst_j <= 1e-9);
    }
    const Reply tex = d.Get(S(id, "/model/code?lang=latex"));
    INFO(tex.text);
    REQUIRE(tex.status == 200);
    CHECK(tex.text.rfind("% sindyrld model version " + version, 0) == 0);
    CHECK(tex.text.find("\\begin{aligned}\n\\dot{\\mathrm{x}} &= \\mathrm{x\\_dot} \\\\\n"
                        "\\dot{\\mathrm{x\\_dot}} + 0.12") != std::string::npos);
    CHECK(tex.text.find("\\,\\mathrm{cos\\_th}\\,\\dot{\\mathrm{thdot}} &= ") != std::string::npos);
    CHECK(tex.text.find(
              "\\dot{\\mathrm{cos\\_th}} &= -\\mathrm{sin\\_th}\\,\\mathrm{thdot} \\\\\n") !=
          std::string::npos);
    CHECK(tex.text.find("\\dot{\\mathrm{thdot}} + 3") != std::string::npos);
    CHECK(tex.text.find("\\,\\mathrm{cos\\_th}\\,\\dot{\\mathrm{x\\_dot}} &= -29.4") !=
          std::string::npos);
  }
}

TEST_CASE("model/code refuses a bad lang, an nn model and a dqn session, naming lang",
          "[model][code]") {
  Daemon d;
  auto check = [](const Reply& r, int status, const std::string& code, const std::string& text) {
    INFO(r.text);
    CHECK(r.status == status);
    CHECK(r.Code() == code);
    CHECK(r.Message().find(text) != std::string::npos);
  };
  check(d.Get(S("nope", "/model/code?lang=c")), 404, "not_found", "nope");
  const std::string id = d.CreateSession(Config("forward", false));
  check(d.Get(S(id, "/model/code?lang=c")), 409, "not_ready", "no fitted model");
  check(d.Get(S(id, "/model/code")), 400, "invalid_argument", "lang is required");
  check(d.Get(S(id, "/model/code?lang=java")), 400, "invalid_argument",
        "lang must be one of c, python, latex, not 'java'");
  check(d.Get(S(id, "/model/code?lang=c&lang=python")), 400, "invalid_argument",
        "lang is given more than once");
  check(d.Get(S(id, "/model/code?lang=c&digits=3")), 400, "invalid_argument",
        "'digits' is not a query parameter of this endpoint (it takes lang)");

  json nn = Config("forward", false);
  nn["model"] = {{"kind", "nn"}, {"nn", {{"steps", 5}, {"first_steps", 5}, {"seed", 1}}}};
  const std::string nn_id = d.CreateSession(nn);
  json list = json::array();
  for (const auto& z : Points(40, 3)) {
    list.push_back({{"x", {z[0], z[1], z[2]}}, {"u", {z[3]}}, {"x_next", {z[0], z[1], z[2]}}});
  }
  REQUIRE(d.Post(S(nn_id, "/transitions"), {{"transitions", list}}).status == 200);
  REQUIRE(d.Post(S(nn_id, "/refit"), json::object()).status == 200);
  check(d.Get(S(nn_id, "/model/code?lang=python")), 400, "invalid_argument",
        "lang=python: a model of kind nn has no equations to export");

  json dqn = LinearConfig();
  dqn["agent"] = {{"kind", "dqn"}};
  const Reply created = d.Post("/v1/sessions", dqn);
  INFO(created.text);
  REQUIRE(created.status == 201);
  check(d.Get(S(created.body["id"].get<std::string>(), "/model/code?lang=c")), 400,
        "invalid_argument", "lang=c: ");
}
