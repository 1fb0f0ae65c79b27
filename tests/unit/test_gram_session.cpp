// Sessions refit their configured window from the running statistics when the Gram rule
// allows it, and otherwise (or for any other window) exactly as before.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "core/random.hpp"
#include "learner/dqn_learner.hpp"
#include "learner/sparse_learner.hpp"
#include "optimizer/stlsq.hpp"
#include "session/session.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using test::MaxScaledDiff;
using test::Str;

SessionConfig Config(const std::vector<std::string>& states, int degree, int64_t window,
                     int64_t capacity, const std::string& kind = "sindy") {
  SessionConfig c;
  c.state_names = states;
  c.action_names = {"u"};
  c.dt = 0.05;
  c.u_low = Eigen::VectorXd::Constant(1, -4.0);
  c.u_high = Eigen::VectorXd::Constant(1, 4.0);
  c.model.kind = *ParseModelKind(kind);
  c.model.library.polynomial_degree = degree;
  c.model.stlsq.threshold = 0.05;
  c.model.stlsq.alpha = 1e-4;
  c.model.ridge.alpha = 1e-3;
  c.buffer_capacity = capacity;
  c.refit.every = 25;
  c.refit.window = window;
  c.refit.min_samples = 100;
  CostTerm effort;
  effort.kind = CostTerm::Kind::kAction;
  c.cost = Cost({effort});
  return c;
}

// Oscillator-like transitions over (p, v): well conditioned for a degree-3 library.
std::vector<Transition> Oscillator(int n, uint64_t seed) {
  Rng rng(seed);
  std::vector<Transition> out;
  for (int i = 0; i < n; ++i) {
    Transition tr;
    tr.x = Eigen::Vector2d(rng.Uniform(-1.5, 1.5), rng.Uniform(-1.5, 1.5));
    tr.u = Eigen::VectorXd::Constant(1, rng.Uniform(-4, 4));
    const Eigen::Vector2d f(tr.x(1), -2 * tr.x(0) - 0.3 * tr.x(1) + tr.u(0));
    tr.x_next = tr.x + 0.05 * f + Eigen::Vector2d(1e-3 * rng.Normal(), 1e-3 * rng.Normal());
    out.push_back(tr);
  }
  return out;
}

// Noise-free pendulum observations on the unit circle: ΘᵀΘ of a degree-2 library is singular.
std::vector<Transition> UnitCircle(int n, uint64_t seed) {
  Rng rng(seed);
  std::vector<Transition> out;
  for (int i = 0; i < n; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI), w = rng.Uniform(-2, 2), u = rng.Uniform(-4, 4);
    const double th1 = th + 0.05 * w, w1 = w + 0.05 * (-9.81 * std::sin(th) - 0.1 * w + u);
    Transition tr;
    tr.x = Eigen::Vector3d(std::cos(th), std::sin(th), w);
    tr.u = Eigen::VectorXd::Constant(1, u);
    tr.x_next = Eigen::Vector3d(std::cos(th1), std::sin(th1), w1);
    out.push_back(tr);
  }
  return out;
}

// The exact fit of the last `window` pushed transitions, as the session did before.
FitResult ExactFit(const Session& s, const std::vector<Transition>& pushed, size_t window) {
  const size_t n = std::min(window, pushed.size());
  const int nx = s.config().state_dim();
  Eigen::MatrixXd x(n, nx), u(n, 1), x_next(n, nx);
  for (size_t i = 0; i < n; ++i) {
    const Transition& tr = pushed[pushed.size() - n + i];
    x.row(static_cast<Eigen::Index>(i)) = tr.x.transpose();
    u.row(static_cast<Eigen::Index>(i)) = tr.u.transpose();
    x_next.row(static_cast<Eigen::Index>(i)) = tr.x_next.transpose();
  }
  Eigen::MatrixXd theta;
  s.learner().library()->Evaluate(x, u, &theta);
  const Eigen::MatrixXd y = (x_next - x) / s.config().dt;
  return s.config().model.kind == ModelKind::kLs ? FitRidge(theta, y, s.config().model.ridge)
                                                 : FitStlsq(theta, y, s.config().model.stlsq);
}

bool SameBits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
}

const Eigen::MatrixXd& Coefficients(const Session& s) {
  return s.current_model()->sparse()->coefficients();
}

TEST_CASE("Session refits from the statistics agree with the exact refits", "[gram][session]") {
  const std::string kind = GENERATE(std::string("sindy"), std::string("ls"));
  const int64_t window = GENERATE(int64_t{400}, int64_t{0});
  CAPTURE(kind, window);
  Session s("gram", Config({"p", "v"}, 3, window, 1500, kind), 0.0);
  const std::vector<Transition> data = Oscillator(4000, 3);
  std::vector<Transition> pushed;
  Rng sizes(4);
  int refits = 0, checked = 0, differs = 0;
  for (size_t i = 0; i < data.size();) {
    const size_t n = std::min<size_t>(1 + sizes.NextU64() % 60, data.size() - i);
    const std::vector<Transition> batch(data.begin() + static_cast<long>(i),
                                        data.begin() + static_cast<long>(i + n));
    i += n;
    pushed.insert(pushed.end(), batch.begin(), batch.end());
    if (!s.AddTransitions(batch, {}).refit || refits++ % 3 != 0) continue;
    const FitResult exact = ExactFit(s, pushed, window > 0 ? 400 : 1500);
    CAPTURE(pushed.size(), Str(Coefficients(s)), Str(exact.coefficients));
    CHECK(MaxScaledDiff(Coefficients(s), exact.coefficients) <= 1e-9);
    CHECK(s.current_model()->sparse()->fit().support == exact.support);
    CHECK(s.current_model()->sparse()->fit().samples == exact.samples);
    if (!SameBits(Coefficients(s), exact.coefficients)) ++differs;
    ++checked;
  }
  CHECK(checked > 15);
  // The statistics were used: their rounding is not QR's, so the last bits differ.
  CHECK(differs > checked / 2);
}

TEST_CASE("Session refits take the exact path where the statistics would not do",
          "[gram][session]") {
  SECTION("a singular library: the unit-circle pendulum") {
    Session s("circle", Config({"cos_th", "sin_th", "thdot"}, 2, 400, 5000), 0.0);
    const std::vector<Transition> data = UnitCircle(1000, 5);
    std::vector<Transition> pushed;
    for (size_t i = 0; i < data.size(); i += 50) {
      const std::vector<Transition> batch(data.begin() + static_cast<long>(i),
                                          data.begin() + static_cast<long>(i + 50));
      pushed.insert(pushed.end(), batch.begin(), batch.end());
      if (!s.AddTransitions(batch, {}).refit) continue;
      // Bit for bit the exact fit: the rule sent it there.
      CHECK(SameBits(Coefficients(s), ExactFit(s, pushed, 400).coefficients));
    }
  }
  SECTION("a window other than the configured one") {
    Session s("other", Config({"p", "v"}, 3, 400, 5000), 0.0);
    const std::vector<Transition> data = Oscillator(900, 6);
    s.AddTransitions(data, {});
    s.Refit(650);
    CHECK(SameBits(Coefficients(s), ExactFit(s, data, 650).coefficients));
    s.Refit(0);
    CHECK(SameBits(Coefficients(s), ExactFit(s, data, 900).coefficients));
    s.Refit();  // the configured window again: the statistics
    CHECK(MaxScaledDiff(Coefficients(s), ExactFit(s, data, 400).coefficients) <= 1e-9);
  }
  SECTION("too few transitions is still not_ready") {
    Session s("few", Config({"p", "v"}, 3, 400, 5000), 0.0);
    s.AddTransitions(Oscillator(10, 7), {});
    CHECK_THROWS_AS(s.Refit(), Error);
    try {
      s.Refit();
    } catch (const Error& e) {
      CHECK(e.code() == ErrorCode::kNotReady);
      CHECK(std::string(e.what()).find("holds 10 transitions") != std::string::npos);
    }
  }
}

}  // namespace
}  // namespace sindyrl
