// POST .../linearize and .../lqr on a real daemon: the pendulum example's fitted model, whose A
// and B must be the analytic Jacobian of its own coefficients and whose A_d, B_d the Euler step
// with the angle pair's projection; an ensemble's members; the LQR gain at the upright against
// the model's own linearization; and every refusal the contract names.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <complex>
#include <sstream>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

using Mat = std::vector<std::vector<double>>;

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

json Example() {
  return json::parse(
      ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_session.json"));
}

json Transitions() {
  return json::parse(
      ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_transitions.json"));
}

// A session of `config` fitted on the example's transitions; returns its id.
std::string Fitted(Daemon& d, const json& config) {
  const std::string id = d.CreateSession(config);
  REQUIRE(d.Post(S(id, "/transitions"), Transitions()).status == 200);
  const Reply refit = d.Post(S(id, "/refit"), json::object());
  INFO(refit.text);
  REQUIRE(refit.status == 200);
  return id;
}

void CheckError(const Reply& r, int status, const std::string& code, const std::string& words) {
  INFO(r.text);
  CHECK(r.status == status);
  CHECK(r.Code() == code);
  CHECK(r.Message().find(words) != std::string::npos);
}

Mat Zeros(size_t rows, size_t cols) { return Mat(rows, std::vector<double>(cols, 0.0)); }

Mat Multiply(const Mat& a, const Mat& b) {
  Mat c = Zeros(a.size(), b[0].size());
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t k = 0; k < b.size(); ++k) {
      for (size_t j = 0; j < b[0].size(); ++j) c[i][j] += a[i][k] * b[k][j];
    }
  }
  return c;
}

Mat ToMat(const json& rows) { return rows.get<Mat>(); }

// Largest |a − b| / max(1, |b|).
double Diff(const Mat& a, const Mat& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    REQUIRE(a[i].size() == b[i].size());
    for (size_t j = 0; j < a[i].size(); ++j) {
      worst = std::max(worst, std::abs(a[i][j] - b[i][j]) / std::max(1.0, std::abs(b[i][j])));
    }
  }
  return worst;
}

// The model of a report's features (PySINDy's monomial names: "1", "x", "x y", "x^2") and
// coefficients, evaluated and differentiated by hand.
class Monomials {
 public:
  Monomials(const json& features, const std::vector<std::string>& variables) {
    for (const json& feature : features) {
      const std::string name = feature.get<std::string>();
      std::vector<std::pair<size_t, int>> term;  // variable, power
      std::istringstream in(name);
      std::string factor;
      while (in >> factor) {
        if (factor == "1") continue;
        const size_t caret = factor.find('^');
        const std::string var = factor.substr(0, caret);
        const auto it = std::find(variables.begin(), variables.end(), var);
        REQUIRE(it != variables.end());
        term.emplace_back(static_cast<size_t>(it - variables.begin()),
                          caret == std::string::npos ? 1 : std::stoi(factor.substr(caret + 1)));
      }
      terms_.push_back(std::move(term));
    }
  }

  // Σ_j ξ_ij θ_j(z) per state i.
  std::vector<double> Value(const Mat& xi, const std::vector<double>& z) const {
    std::vector<double> f(xi.size(), 0.0);
    for (size_t j = 0; j < terms_.size(); ++j) {
      double theta = 1.0;
      for (const auto& [v, p] : terms_[j]) theta *= std::pow(z[v], p);
      for (size_t i = 0; i < xi.size(); ++i) f[i] += xi[i][j] * theta;
    }
    return f;
  }

  // Σ_j ξ_ij ∂θ_j/∂z_v.
  Mat Jacobian(const Mat& xi, const std::vector<double>& z) const {
    Mat jac = Zeros(xi.size(), z.size());
    for (size_t j = 0; j < terms_.size(); ++j) {
      for (size_t k = 0; k < terms_[j].size(); ++k) {
        double slope =
            terms_[j][k].second * std::pow(z[terms_[j][k].first], terms_[j][k].second - 1);
        for (size_t l = 0; l < terms_[j].size(); ++l) {
          if (l != k) slope *= std::pow(z[terms_[j][l].first], terms_[j][l].second);
        }
        for (size_t i = 0; i < xi.size(); ++i) jac[i][terms_[j][k].first] += xi[i][j] * slope;
      }
    }
    return jac;
  }

 private:
  std::vector<std::vector<std::pair<size_t, int>>> terms_;
};

const std::vector<std::string> kVariables = {"cos_th", "sin_th", "thdot", "u"};
constexpr double kDt = 0.05;

// What linearize must answer for the coefficients xi at (x, u): A, B by hand, and the Euler
// step x + dt·f followed by the projection of (cos_th, sin_th), (I − p·pᵀ)/r on the pair's rows.
void CheckAgainstCoefficients(const json& answer, const Monomials& lib, const Mat& xi,
                              const std::vector<double>& x, double u) {
  const std::vector<double> z = {x[0], x[1], x[2], u};
  const Mat jac = lib.Jacobian(xi, z);
  Mat a = Zeros(3, 3), b = Zeros(3, 1);
  for (size_t i = 0; i < 3; ++i) {
    for (size_t j = 0; j < 3; ++j) a[i][j] = jac[i][j];
    b[i][0] = jac[i][3];
  }
  CHECK(Diff(ToMat(answer["A"]), a) <= 1e-12);
  CHECK(Diff(ToMat(answer["B"]), b) <= 1e-12);
  const std::vector<double> f = lib.Value(xi, z);
  const double pc = x[0] + kDt * f[0], ps = x[1] + kDt * f[1];
  const double r = std::hypot(pc, ps), c = pc / r, s = ps / r;
  const Mat project = {
      {(1 - c * c) / r, -c * s / r, 0}, {-c * s / r, (1 - s * s) / r, 0}, {0, 0, 1}};
  Mat step_a = a, step_b = b;
  for (size_t i = 0; i < 3; ++i) {
    for (size_t j = 0; j < 3; ++j) step_a[i][j] = (i == j ? 1.0 : 0.0) + kDt * a[i][j];
    step_b[i][0] = kDt * b[i][0];
  }
  CHECK(Diff(ToMat(answer["A_d"]), Multiply(project, step_a)) <= 1e-12);
  CHECK(Diff(ToMat(answer["B_d"]), Multiply(project, step_b)) <= 1e-12);
}

const std::vector<std::vector<double>> kPoints = {
    {1.0, 0.0, 0.0}, {-1.0, 0.0, 0.0}, {0.6, 0.8, -1.5}, {-0.28, -0.96, 2.25}};

}  // namespace

TEST_CASE("linearize: the fitted pendulum's A and B are its coefficients' Jacobian",
          "[linearize]") {
  Daemon d;
  const std::string id = Fitted(d, Example());
  const Reply model = d.Get(S(id, "/model"));
  REQUIRE(model.status == 200);
  const Monomials lib(model.body["features"], kVariables);
  const Mat xi = ToMat(model.body["coefficients"]);
  for (const std::vector<double>& x : kPoints) {
    for (double u : {0.0, 1.5}) {
      CAPTURE(x, u);
      const Reply r = d.Post(S(id, "/linearize"), {{"x", x}, {"u", {u}}, {"t", 0.25}});
      INFO(r.text);
      REQUIRE(r.status == 200);
      CHECK(r.body["model_version"] == model.body["version"]);
      CHECK_FALSE(r.body.contains("members"));
      CheckAgainstCoefficients(r.body, lib, xi, x, u);
    }
  }
  // Nothing about the session changed.
  CHECK(d.Get(S(id, "/model")).body == model.body);
}

TEST_CASE("linearize: an ensemble's aggregate and its members", "[linearize]") {
  Daemon d;
  json config = Example();
  config["model"]["ensemble"] = {{"n_models", 5}, {"seed", 3}};
  const std::string id = Fitted(d, config);
  const Reply model = d.Get(S(id, "/model?members=true"));
  REQUIRE(model.status == 200);
  const Monomials lib(model.body["features"], kVariables);
  const std::vector<double> x = {0.6, 0.8, -1.5};
  const Reply r = d.Post(S(id, "/linearize"), {{"x", x}, {"u", {0.5}}, {"members", true}});
  INFO(r.text);
  REQUIRE(r.status == 200);
  CheckAgainstCoefficients(r.body, lib, ToMat(model.body["coefficients"]), x, 0.5);
  REQUIRE(r.body["members"].size() == 5);
  bool differ = false;
  for (size_t m = 0; m < 5; ++m) {
    CAPTURE(m);
    CheckAgainstCoefficients(r.body["members"][m], lib, ToMat(model.body["members"][m]), x, 0.5);
    differ = differ || r.body["members"][m]["A"] != r.body["A"];
  }
  CHECK(differ);  // bagged members are not the aggregate
  // members on a model without an ensemble is refused, naming the field.
  const std::string plain = Fitted(d, Example());
  CheckError(d.Post(S(plain, "/linearize"), {{"x", x}, {"u", {0.5}}, {"members", true}}), 400,
             "invalid_argument", "members applies to an ensemble");
}

TEST_CASE("lqr: the gain at the pendulum's upright stabilizes the model's own step",
          "[linearize]") {
  Daemon d;
  const std::string id = Fitted(d, Example());
  const json at = {{"x", {-1.0, 0.0, 0.0}}, {"u", {0.0}}};
  const Reply r = d.Post(S(id, "/lqr"), at);
  INFO(r.text);
  REQUIRE(r.status == 200);
  // The defaults: the Gauss–Newton Hessian of wrap(θ − π)² + 0.1·θ̇² + 0.001·u² at the upright,
  // ∇θ = (−sin, cos)/1 = (0, −1).
  CHECK(ToMat(r.body["Q"]) == Mat{{0, 0, 0}, {0, 2, 0}, {0, 0, 0.2}});
  CHECK(ToMat(r.body["R"]) == Mat{{0.002}});
  const Mat k = ToMat(r.body["K"]);
  REQUIRE(k.size() == 1);
  REQUIRE(k[0].size() == 3);
  REQUIRE(ToMat(r.body["P"]).size() == 3);

  const Reply lin = d.Post(S(id, "/linearize"), at);
  REQUIRE(lin.status == 200);
  Mat closed = ToMat(lin.body["A_d"]);
  const Mat bk = Multiply(ToMat(lin.body["B_d"]), k);
  for (size_t i = 0; i < 3; ++i) {
    for (size_t j = 0; j < 3; ++j) closed[i][j] -= bk[i][j];
  }
  // ρ(A_d − B_d·K) < 1 by counts: its powers vanish.
  Mat power = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (int n = 0; n < 5000; ++n) power = Multiply(closed, power);
  double largest = 0.0;
  for (const auto& row : power) {
    for (double v : row) largest = std::max(largest, std::abs(v));
  }
  CHECK(largest < 1e-6);
  // The reported eigenvalues are that matrix's: its characteristic polynomial's coefficients.
  const json& ev = r.body["closed_loop_eigenvalues"];
  REQUIRE(ev.size() == 3);
  std::vector<std::complex<double>> l;
  for (const json& e : ev) l.emplace_back(e[0].get<double>(), e[1].get<double>());
  const std::complex<double> sum = l[0] + l[1] + l[2];
  const std::complex<double> pairs = l[0] * l[1] + l[0] * l[2] + l[1] * l[2];
  const std::complex<double> product = l[0] * l[1] * l[2];
  const Mat& m = closed;
  const double trace = m[0][0] + m[1][1] + m[2][2];
  const double minors = m[0][0] * m[1][1] - m[0][1] * m[1][0] + m[0][0] * m[2][2] -
                        m[0][2] * m[2][0] + m[1][1] * m[2][2] - m[1][2] * m[2][1];
  const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                     m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                     m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  CHECK(std::abs(sum - trace) < 1e-9);
  CHECK(std::abs(pairs - minors) < 1e-9);
  CHECK(std::abs(product - det) < 1e-9);
  CHECK(std::abs(l[0]) == Approx(r.body["spectral_radius"].get<double>()));
  CHECK(r.body["spectral_radius"].get<double>() < 1.0);

  // Given weights are used as given.
  const json weights = {{"x", {-1.0, 0.0, 0.0}},
                        {"u", {0.0}},
                        {"Q", {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}},
                        {"R", {{0.5}}}};
  const Reply given = d.Post(S(id, "/lqr"), weights);
  INFO(given.text);
  REQUIRE(given.status == 200);
  CHECK(ToMat(given.body["R"]) == Mat{{0.5}});
  CHECK(given.body["K"] != r.body["K"]);
}

TEST_CASE("linearize and lqr: the errors the contract names", "[linearize]") {
  Daemon d;
  const json at = {{"x", {-1.0, 0.0, 0.0}}, {"u", {0.0}}};
  const std::string empty = d.CreateSession(Example());
  CheckError(d.Post(S(empty, "/linearize"), at), 409, "not_ready", "no fitted model");
  CheckError(d.Post(S(empty, "/lqr"), at), 409, "not_ready", "no fitted model");
  CheckError(d.Post(S("0123456789abcdef", "/lqr"), at), 404, "not_found", "no session");

  const std::string id = Fitted(d, Example());
  CheckError(d.Post(S(id, "/linearize"), {{"x", {1.0, 0.0}}, {"u", {0.0}}}), 400,
             "invalid_argument", "x has 2 values; this session's state has 3");
  CheckError(d.Post(S(id, "/linearize"), {{"x", {1.0, 0.0, 0.0}}}), 400, "invalid_argument",
             "u is required");
  CheckError(d.Post(S(id, "/linearize"), {{"x", {1.0, 0.0, 0.0}}, {"u", {0.0}}, {"dt", 1}}), 400,
             "invalid_argument", "dt is not a known field");
  json q = at;
  q["Q"] = {{1, 0}, {0, 1}};
  CheckError(d.Post(S(id, "/lqr"), q), 400, "invalid_argument", "Q has 2 rows");
  q["Q"] = {{1, 0.5, 0}, {0, 1, 0}, {0, 0, 1}};
  CheckError(d.Post(S(id, "/lqr"), q), 400, "invalid_argument",
             "Q is not symmetric: Q[0][1] = 0.5 but Q[1][0] = 0");
  q["Q"] = {{1, 0, 0}, {0, -1, 0}, {0, 0, 1}};
  CheckError(d.Post(S(id, "/lqr"), q), 400, "invalid_argument", "Q must be positive semidefinite");
  json r = at;
  r["R"] = {{0.0}};
  CheckError(d.Post(S(id, "/lqr"), r), 400, "invalid_argument", "R must be positive definite");
  r["R"] = {{1.0, 0.0}};
  CheckError(d.Post(S(id, "/lqr"), r), 400, "invalid_argument", "R[0] has 2 values");

  // Without an action term the default R is 0: refused, naming the cost.
  json no_action = Example();
  no_action["cost"]["terms"].erase(2);
  const std::string free = Fitted(d, no_action);
  CheckError(d.Post(S(free, "/lqr"), at), 400, "invalid_argument",
             "cost has no action term with a positive weight for 'u'");
  json with_r = at;
  with_r["R"] = {{0.01}};
  CHECK(d.Post(S(free, "/lqr"), with_r).status == 200);

  // a' = a: unstable, and the action reaches only b. Fitted exactly from Euler-made data.
  json config = {{"state_names", {"a", "b"}},
                 {"action_names", {"u"}},
                 {"dt", 0.1},
                 {"action_bounds", {{"low", {-1}}, {"high", {1}}}},
                 {"model", {{"kind", "sindy"}, {"library", {{"polynomial_degree", 1}}}}},
                 {"refit", {{"every", 0}}},
                 {"cost",
                  {{"terms",
                    {{{"state", "a"}, {"target", 0}, {"weight", 1}},
                     {{"state", "b"}, {"target", 0}, {"weight", 1}},
                     {{"action", "u"}, {"weight", 0.01}}}}}}};
  const std::string unstable = d.CreateSession(config);
  json batch = json::array();
  for (int i = 0; i < 20; ++i) {
    const double a = 0.1 * (i % 7) - 0.3, b = 0.05 * (i % 5) - 0.1, u = 0.1 * (i % 3) - 0.1;
    batch.push_back({{"x", {a, b}}, {"u", {u}}, {"x_next", {a + 0.1 * a, b + 0.1 * u}}});
  }
  REQUIRE(d.Post(S(unstable, "/transitions"), {{"transitions", batch}}).status == 200);
  REQUIRE(d.Post(S(unstable, "/refit"), json::object()).status == 200);
  const json origin = {{"x", {0.0, 0.0}}, {"u", {0.0}}};
  const Reply lin = d.Post(S(unstable, "/linearize"), origin);
  REQUIRE(lin.status == 200);
  CHECK(Diff(ToMat(lin.body["A_d"]), Mat{{1.1, 0.0}, {0.0, 1.0}}) <= 1e-9);
  CheckError(d.Post(S(unstable, "/lqr"), origin), 422, "no_solution",
             "no stabilizing LQR solution");
  // Q not weighting a: P settles, but the closed loop keeps a's eigenvalue 1.1.
  json unweighted = origin;
  unweighted["Q"] = {{0, 0}, {0, 1}};
  CheckError(d.Post(S(unstable, "/lqr"), unweighted), 422, "no_solution", "spectral radius 1.1");
  // The daemon is still there.
  CHECK(d.Get("/healthz").status == 200);
}
