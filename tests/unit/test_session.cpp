// Session: validation of pushed batches, automatic and manual refits (checked end to end
// against a PySINDy fixture), acting and predicting before and after the first fit.

#include <catch2/catch.hpp>
#include <cmath>
#include <functional>

#include "learner/dqn_learner.hpp"
#include "learner/sparse_learner.hpp"
#include "session/session.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;
using test::ToVector;

const nlohmann::json& Case(const std::string& name) {
  static const nlohmann::json fixture = test::LoadFixture("stlsq_cases.json");
  for (const auto& c : fixture["cases"])
    if (c["name"] == name) return c;
  throw std::runtime_error("no fixture case " + name);
}

// The API example's pendulum session, with the optimizer of the fixture case.
SessionConfig PendulumConfig(const nlohmann::json& c) {
  SessionConfig config;
  config.name = "pendulum";
  config.state_names = c["state_names"].get<Names>();
  config.action_names = c["action_names"].get<Names>();
  config.dt = c["dt"];
  config.u_low = Eigen::VectorXd::Constant(1, -4.0);
  config.u_high = Eigen::VectorXd::Constant(1, 4.0);
  config.angles = {AnglePair{0, 1}};
  // PySINDy's library: the identity cos² + sin² = 1 is not used to leave terms out.
  config.model.library.angle_identities = AngleIdentities::kKeep;
  config.model.library.polynomial_degree = c["library"]["polynomial_degree"].get<int>();
  config.model.stlsq.threshold = c["optimizer"]["threshold"];
  config.model.stlsq.alpha = c["optimizer"]["alpha"];
  config.planner.horizon = 10;
  config.planner.population = 64;
  CostTerm angle;
  angle.kind = CostTerm::Kind::kAngle;
  angle.index = 0;
  angle.sin_index = 1;
  angle.target = M_PI;
  config.cost = Cost({angle});
  return config;
}

std::vector<Transition> Transitions(const nlohmann::json& c, size_t begin, size_t end) {
  std::vector<Transition> out;
  for (size_t i = begin; i < end; ++i) {
    const auto& t = c["transitions"][i];
    out.push_back(Transition{ToVector(t["x"]), ToVector(t["u"]), ToVector(t["x_next"]), 0.0});
  }
  return out;
}

ErrorCode CodeOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.code();
  }
  FAIL("no sindyrl::Error thrown");
  return ErrorCode::kInternal;
}

TEST_CASE("session: before the first fit", "[session]") {
  const auto& c = Case("pendulum_api_defaults");
  Session session("s1", PendulumConfig(c), 12.5);
  CHECK(session.id() == "s1");
  CHECK(session.created_at() == 12.5);
  CHECK(session.current_model() == nullptr);
  CHECK(session.model_version() == 0);
  CHECK(session.history().empty());
  CHECK(session.learner().library()->size() == 15);

  const Eigen::Vector3d x(1.0, 0.0, 0.0);
  CHECK(CodeOf([&] { session.Predict(x, Eigen::MatrixXd::Zero(3, 1), 0.0); }) ==
        ErrorCode::kNotReady);
  for (int i = 0; i < 20; ++i) {
    const ActResult a = session.Act(x, 0.0, ActOptions{});
    CHECK(a.source == "exploration");
    CHECK(a.model_version == 0);
    CHECK_FALSE(a.expected_cost.has_value());
    REQUIRE(a.u.size() == 1);
    CHECK(a.u(0) >= -4.0);
    CHECK(a.u(0) <= 4.0);
  }
  // Fewer samples than the library's 15 features: not ready, and nothing published.
  session.AddTransitions(Transitions(c, 0, 10), std::vector<bool>(10, false));
  CHECK(CodeOf([&] { session.Refit(); }) == ErrorCode::kNotReady);
  CHECK(session.model_version() == 0);
}

TEST_CASE("session: a bad batch is refused whole, naming the field", "[session]") {
  const auto& c = Case("pendulum_api_defaults");
  Session session("s", PendulumConfig(c), 0.0);
  session.AddTransitions(Transitions(c, 0, 3), std::vector<bool>(3, false));
  REQUIRE(session.buffer_size() == 3);

  auto refused = [&](std::vector<Transition> batch, const std::string& field) {
    CAPTURE(field);
    std::string message;
    try {
      session.AddTransitions(batch, std::vector<bool>(batch.size(), false));
    } catch (const Error& e) {
      CHECK(e.code() == ErrorCode::kInvalidArgument);
      message = e.what();
    }
    CAPTURE(message);
    CHECK(message.find(field) != std::string::npos);
    CHECK(session.buffer_size() == 3);  // nothing of the batch stored
  };
  std::vector<Transition> batch = Transitions(c, 3, 6);
  batch[1].x = Eigen::Vector2d(1.0, 0.0);
  refused(batch, "transitions[1].x");
  batch = Transitions(c, 3, 6);
  batch[2].u(0) = NAN;
  refused(batch, "transitions[2].u");
  batch = Transitions(c, 3, 6);
  batch[0].x_next(2) = INFINITY;
  refused(batch, "transitions[0].x_next");

  // A time that overflows: the previous t + dt is inf for an untimed transition.
  SessionConfig huge_dt = PendulumConfig(c);
  huge_dt.dt = 1e308;
  Session overflowing("o", huge_dt, 0.0);
  batch = Transitions(c, 3, 5);
  batch[0].t = 1e308;
  std::string message;
  try {
    overflowing.AddTransitions(batch, {true, false});
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kInvalidArgument);
    message = e.what();
  }
  CAPTURE(message);
  CHECK(message.find("transitions[1].t") != std::string::npos);
  CHECK(overflowing.buffer_size() == 0);
}

TEST_CASE("session: automatic refit reproduces PySINDy on the same window", "[session]") {
  const auto& c = Case("pendulum_api_defaults");
  const auto& expected = c["expected"];
  SessionConfig config = PendulumConfig(c);
  config.refit.every = 25;
  config.refit.min_samples = 100;
  config.refit.window = 400;
  Session session("s", config, 0.0);

  // 99 transitions: below min_samples, no fit.
  PushResult r = session.AddTransitions(Transitions(c, 0, 99), std::vector<bool>(99, false));
  CHECK(r.accepted == 99);
  CHECK(r.buffer_size == 99);
  CHECK_FALSE(r.refit);
  CHECK(r.model_version == 0);
  // The rest: due, and fitted on all 200 (window 400).
  r = session.AddTransitions(Transitions(c, 99, 200), std::vector<bool>(101, false));
  CHECK(r.accepted == 101);
  CHECK(r.refit);
  CHECK(r.model_version == 1);
  const SnapshotPtr m = session.current_model();
  REQUIRE(m != nullptr);
  CHECK(m->version == 1);
  CHECK(m->at_transition == 200);
  CHECK(m->sparse()->features() == expected["features"].get<Names>());
  CHECK(m->sparse()->equations() == expected["equations"].get<Names>());
  REQUIRE(m->sparse() != nullptr);
  CHECK(m->sparse()->kind() == "sindy");
  CHECK(m->sparse()->fit().samples == 200);
  CHECK(test::MaxScaledDiff(m->sparse()->coefficients(), test::ToMatrix(expected["coefficients"])) <
        1e-9);

  // 24 more: not yet due; the 25th triggers the next fit.
  r = session.AddTransitions(Transitions(c, 0, 24), std::vector<bool>(24, false));
  CHECK_FALSE(r.refit);
  CHECK(r.model_version == 1);
  r = session.AddTransitions(Transitions(c, 24, 25), std::vector<bool>(1, false));
  CHECK(r.refit);
  CHECK(r.model_version == 2);
  CHECK(session.current_model()->at_transition == 225);
  CHECK(session.current_model()->sparse()->fit().samples == 225);
  REQUIRE(session.history().size() == 2);
  CHECK(session.history().front()->version == 1);
  CHECK(session.history().back()->version == 2);

  // A manual refit on an explicit window.
  const SnapshotPtr w = session.Refit(50);
  CHECK(w->version == 3);
  CHECK(w->sparse()->fit().samples == 50);
}

TEST_CASE("session: refit.every = 0 fits only on request", "[session]") {
  const auto& c = Case("pendulum_api_defaults");
  SessionConfig config = PendulumConfig(c);
  config.refit.every = 0;
  Session session("s", config, 0.0);
  std::vector<Transition> batch = Transitions(c, 0, 200);
  batch[2].t = 10.0;
  std::vector<bool> has_t(200, false);
  has_t[2] = true;
  const PushResult r = session.AddTransitions(batch, has_t);
  CHECK(r.accepted == 200);
  CHECK_FALSE(r.refit);
  CHECK(session.model_version() == 0);
  CHECK(session.Refit()->version == 1);
  CHECK(session.model_version() == 1);
}

TEST_CASE("session: acting and predicting with a model", "[session]") {
  const auto& c = Case("pendulum_api_defaults");
  SessionConfig config = PendulumConfig(c);
  config.refit.every = 0;
  Session session("s", config, 0.0);
  session.AddTransitions(Transitions(c, 0, 200), std::vector<bool>(200, false));
  REQUIRE(session.Refit()->version == 1);

  const Eigen::Vector3d x(std::cos(0.3), std::sin(0.3), 0.5);
  ActOptions options;
  options.return_plan = true;
  const ActResult a = session.Act(x, 1.0, options);
  CHECK(a.source == "planner");
  CHECK(a.model_version == 1);
  REQUIRE(a.u.size() == 1);
  CHECK(std::abs(a.u(0)) <= 4.0);
  CHECK(a.expected_cost.has_value());
  CHECK(a.plan.rows() == 10);
  CHECK(a.plan.cols() == 1);
  options.return_plan = false;
  options.explore = true;
  CHECK(session.Act(x, 1.0, options).source == "exploration");

  Eigen::MatrixXd u(5, 1);
  u << 1.0, -1.0, 0.5, 0.0, 2.0;
  const Eigen::MatrixXd states = session.Predict(x, u, 0.0);
  REQUIRE(states.rows() == 6);
  REQUIRE(states.cols() == 3);
  CHECK(states.row(0) == x.transpose());
  const Eigen::MatrixXd same =
      Rollout(*session.current_model()->dynamics(), config.Problem(), x, 0.0, u);
  CHECK(states == same);
  for (int k = 1; k < 6; ++k) CHECK(std::hypot(states(k, 0), states(k, 1)) == Approx(1.0));
}

}  // namespace
}  // namespace sindyrl
