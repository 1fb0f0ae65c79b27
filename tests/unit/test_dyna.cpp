// agent.kind dyna in process: a session's model learner plus a policy trained in each published
// model (learner/dyna_learner.hpp), sync and background, acting with the policy or guiding the
// planner.

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <thread>

#include "session/session.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

// The study's pendulum in (cos θ, sin θ, θ̇): θ̈ = −0.1·θ̇ − 9.81·sin θ + u, u ∈ [−2, 2].
SessionConfig DynaPendulum(DynaOptions::Train train, PolicyTrainerOptions::Kind kind) {
  SessionConfig c;
  c.name = "dyna-pendulum";
  c.state_names = {"cos_th", "sin_th", "thdot"};
  c.action_names = {"u"};
  c.dt = 0.05;
  c.u_low = Eigen::VectorXd::Constant(1, -2.0);
  c.u_high = Eigen::VectorXd::Constant(1, 2.0);
  c.angles = {AnglePair{0, 1}};
  c.model.library.polynomial_degree = 2;
  c.model.stlsq.threshold = 0.05;
  c.refit.every = 0;  // refits by hand
  c.planner.kind = PlannerOptions::Kind::kCem;
  c.planner.horizon = 15;
  c.planner.population = 64;
  c.planner.cem.iterations = 2;
  CostTerm angle;
  angle.kind = CostTerm::Kind::kAngle;
  angle.index = 0;
  angle.sin_index = 1;
  angle.target = M_PI;
  CostTerm effort;
  effort.kind = CostTerm::Kind::kAction;
  effort.index = 0;
  effort.weight = 0.01;
  c.cost = Cost({angle, effort});
  c.agent.kind = AgentKind::kDyna;
  c.agent.dyna.train = train;
  c.agent.dyna.trainer.kind = kind;
  c.agent.dyna.trainer.policy.hidden = {16, 16};
  c.agent.dyna.trainer.rollout_length = 50;
  c.agent.dyna.trainer.ppo.batch = 1000;
  c.agent.dyna.trainer.ppo.minibatch = 100;
  c.agent.dyna.trainer.ppo.epochs = 5;
  c.agent.dyna.trainer.gradient.horizon = 20;
  c.agent.dyna.trainer.gradient.batch = 32;
  c.agent.dyna.steps_per_fit = 20000;
  c.agent.dyna.sparse.samples = 500;
  c.agent.dyna.sparse.library.polynomial_degree = 2;
  return c;
}

std::vector<Transition> RandomTransitions(int n, uint64_t seed) {
  Rng rng(seed);
  std::vector<Transition> out;
  double th = 0.3, w = 0.0;
  for (int i = 0; i < n; ++i) {
    if (i % 50 == 0) {
      th = rng.Uniform(-M_PI, M_PI);
      w = rng.Uniform(-2.0, 2.0);
    }
    const double u = rng.Uniform(-2.0, 2.0);
    Transition tr;
    tr.x = Eigen::Vector3d(std::cos(th), std::sin(th), w);
    const double acc = -0.1 * w - 9.81 * std::sin(th) + u;
    th += 0.05 * w;
    w += 0.05 * acc;
    tr.u = Eigen::VectorXd::Constant(1, u);
    tr.x_next = Eigen::Vector3d(std::cos(th), std::sin(th), w);
    out.push_back(tr);
  }
  return out;
}

}  // namespace

TEST_CASE("dyna: a sync session trains a policy after each refit and acts with it", "[dyna]") {
  for (auto kind : {PolicyTrainerOptions::Kind::kGradient, PolicyTrainerOptions::Kind::kPpo}) {
    INFO(PolicyTrainerKindName(kind));
    Session s("d", DynaPendulum(DynaOptions::Train::kSync, kind), 0.0);
    s.AddTransitions(RandomTransitions(300, 7), {});
    REQUIRE(s.policy() == nullptr);
    const Eigen::Vector3d x(std::cos(0.5), std::sin(0.5), 0.0);
    // Before the first trained policy the planner acts.
    CHECK(s.Act(x, 0.0, {}).source == "exploration");

    s.Refit();
    const PolicyPtr p = s.policy();
    REQUIRE(p != nullptr);
    CHECK(p->version == 1);
    CHECK(p->model_version == 1);
    CHECK(p->trainer == PolicyTrainerKindName(kind));
    CHECK(p->surrogate_steps >= 20000);
    REQUIRE(p->history.size() == 1);
    CHECK(p->value.has_value() == (kind == PolicyTrainerOptions::Kind::kPpo));

    const ActResult a = s.Act(x, 0.0, {});
    CHECK(a.source == "policy");
    CHECK(a.policy_version == 1);
    CHECK(a.u == p->policy.Act(x));
    CHECK(std::abs(a.u(0)) <= 2.0);

    // Warm: the next refit trains the same policy further.
    s.AddTransitions(RandomTransitions(50, 8), {});
    s.Refit();
    const PolicyPtr q = s.policy();
    CHECK(q->version == 2);
    CHECK(q->model_version == 2);
    CHECK(q->history.size() == 2);
    CHECK(q->surrogate_steps >= 2 * 20000);
  }
}

TEST_CASE("dyna: the same seed trains the same policy bits", "[dyna]") {
  auto train = [] {
    Session s("d", DynaPendulum(DynaOptions::Train::kSync, PolicyTrainerOptions::Kind::kPpo), 0.0);
    s.AddTransitions(RandomTransitions(300, 7), {});
    s.Refit();
    return s.policy();
  };
  const PolicyPtr a = train(), b = train();
  const Eigen::Vector3d x(0.2, 0.9, -1.0);
  CHECK(a->policy.Act(x) == b->policy.Act(x));
  CHECK(a->policy.log_std() == b->policy.log_std());
}

TEST_CASE("dyna: guided act seeds the planner with the policy's rollout", "[dyna]") {
  SessionConfig c = DynaPendulum(DynaOptions::Train::kSync, PolicyTrainerOptions::Kind::kGradient);
  c.agent.dyna.act = DynaOptions::ActMode::kGuided;
  Session s("d", c, 0.0);
  s.AddTransitions(RandomTransitions(300, 7), {});
  s.Refit();
  REQUIRE(s.policy() != nullptr);
  const Eigen::Vector3d x(std::cos(0.5), std::sin(0.5), 0.0);
  ActOptions o;
  o.return_plan = true;
  const ActResult a = s.Act(x, 0.0, o);
  CHECK(a.source == "planner");
  CHECK(a.policy_version == 0);
  REQUIRE(a.plan.rows() == c.planner.horizon);
  // CEM's sample 0 is its mean, which the guide set: the plan costs no more than the policy's
  // own rollout in the model.
  const std::optional<PlanGuidance> g =
      s.learner().PlanGuide(*s.current_model()->dynamics(), c.Problem(), x, 0.0, c.planner.horizon);
  REQUIRE(g.has_value());
  CHECK(g->terminal == nullptr);  // the gradient trainer has no value network
  const Eigen::MatrixXd& guide = g->actions;
  Eigen::VectorXd guide_cost;
  RolloutWorkspace ws;
  std::vector<Eigen::MatrixXd> steps;
  for (int k = 0; k < guide.rows(); ++k) steps.push_back(guide.row(k));
  EvaluateSequences(*s.current_model()->dynamics(), c.Problem(), x, 0.0, steps, &guide_cost, &ws);
  REQUIRE(a.expected_cost.has_value());
  CHECK(*a.expected_cost <= guide_cost(0) + 1e-9);
}

TEST_CASE("dyna: guided act with ppo adds the value network as the terminal cost", "[dyna]") {
  SessionConfig c = DynaPendulum(DynaOptions::Train::kSync, PolicyTrainerOptions::Kind::kPpo);
  c.agent.dyna.act = DynaOptions::ActMode::kGuided;
  Session s("d", c, 0.0);
  s.AddTransitions(RandomTransitions(300, 7), {});
  s.Refit();
  const PolicyPtr p = s.policy();
  REQUIRE(p != nullptr);
  REQUIRE(p->value.has_value());
  CHECK(std::isfinite(p->value_scale));
  CHECK(p->value_scale > 0);
  const TerminalCostPtr terminal = ValueTerminalCost(p);
  REQUIRE(terminal != nullptr);
  const Eigen::Vector3d x(std::cos(2.5), std::sin(2.5), 0.3);
  ActOptions o;
  o.return_plan = true;
  const ActResult a = s.Act(x, 0.0, o);
  CHECK(a.source == "planner");
  REQUIRE(a.plan.rows() == c.planner.horizon);
  REQUIRE(a.expected_cost.has_value());
  // The plan's cost is its stage costs in the model plus −scale·V at the state after its last
  // action, and that value is the network's at the filtered state.
  const ModelPtr model = s.current_model()->dynamics();
  std::vector<Eigen::MatrixXd> steps;
  for (int k = 0; k < a.plan.rows(); ++k) steps.push_back(a.plan.row(k));
  Eigen::VectorXd stage;
  Eigen::MatrixXd last;
  RolloutWorkspace ws;
  EvaluateSequences(*model, c.Problem(), x, 0.0, steps, &stage, &ws, c.planner.integrator, &last);
  const Eigen::MatrixXd states = Rollout(*model, c.Problem(), x, 0.0, a.plan, c.planner.integrator);
  CHECK(test::MaxScaledDiff(last, states.bottomRows(1)) < 1e-12);
  Eigen::VectorXd v;
  terminal->Evaluate(last, &v);
  const Eigen::RowVectorXd z =
      (last.row(0) - p->policy.obs_mean()).array() / p->policy.obs_std().array();
  MlpWorkspace mws;
  CHECK(v(0) == Approx(-p->value_scale * p->value->Forward(z, &mws)(0, 0)).epsilon(1e-12));
  CHECK(*a.expected_cost == Approx(stage(0) + v(0)).epsilon(1e-9));
  CHECK(std::abs(v(0)) > 1e-6);  // the terminal cost is really there
  // terminal: none (an extension) plans with the rollout alone.
  SessionConfig none = c;
  none.agent.dyna.terminal = DynaOptions::Terminal::kNone;
  Session n("n", none, 0.0);
  n.AddTransitions(RandomTransitions(300, 7), {});
  n.Refit();
  const std::optional<PlanGuidance> plain =
      n.learner().PlanGuide(*n.current_model()->dynamics(), none.Problem(), x, 0.0, 10);
  REQUIRE(plain.has_value());
  CHECK(plain->terminal == nullptr);
  // Its gradient (iLQR's backward pass starts from it) against central differences.
  Eigen::VectorXd g;
  REQUIRE(terminal->Gradient(last.row(0).transpose(), &g));
  REQUIRE(g.size() == 3);
  for (int i = 0; i < 3; ++i) {
    Eigen::MatrixXd hi = last, lo = last;
    hi(0, i) += 1e-6;
    lo(0, i) -= 1e-6;
    Eigen::VectorXd vh, vl;
    terminal->Evaluate(hi, &vh);
    terminal->Evaluate(lo, &vl);
    CHECK(g(i) == Approx((vh(0) - vl(0)) / 2e-6).epsilon(1e-5).margin(1e-8));
  }
}

TEST_CASE("dyna: background training serves the newest policy and stops with the session",
          "[dyna]") {
  SessionConfig c =
      DynaPendulum(DynaOptions::Train::kBackground, PolicyTrainerOptions::Kind::kGradient);
  {
    Session s("d", c, 0.0);
    s.AddTransitions(RandomTransitions(300, 7), {});
    s.Refit();  // returns before training is done
    s.WaitForLearner();
    const PolicyPtr p = s.policy();
    REQUIRE(p != nullptr);
    CHECK(p->version == 1);
    CHECK(s.Act(Eigen::Vector3d(1, 0, 0), 0.0, {}).source == "policy");
  }
  // A session going away mid-training does not wait for the whole training.
  c.agent.dyna.steps_per_fit = 100000000;
  const auto t0 = std::chrono::steady_clock::now();
  {
    Session s("d", c, 0.0);
    s.AddTransitions(RandomTransitions(300, 7), {});
    s.Refit();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20));
}

TEST_CASE("dyna: agent.policy is validated under its own name", "[dyna]") {
  SessionConfig c = DynaPendulum(DynaOptions::Train::kSync, PolicyTrainerOptions::Kind::kPpo);
  c.agent.dyna.steps_per_fit = 0;
  Issue i = c.Validate();
  REQUIRE(i);
  CHECK(i->field == "agent.policy.steps_per_fit");
  c = DynaPendulum(DynaOptions::Train::kSync, PolicyTrainerOptions::Kind::kPpo);
  c.agent.dyna.trainer.ppo.clip = 2;
  i = c.Validate();
  REQUIRE(i);
  CHECK(i->field == "agent.policy.ppo.clip");
  // The block of the trainer that does not train is checked too.
  c = DynaPendulum(DynaOptions::Train::kSync, PolicyTrainerOptions::Kind::kPpo);
  c.agent.dyna.trainer.gradient.horizon = 0;
  i = c.Validate();
  REQUIRE(i);
  CHECK(i->field == "agent.policy.gradient.horizon");
  c = DynaPendulum(DynaOptions::Train::kSync, PolicyTrainerOptions::Kind::kPpo);
  c.agent.dyna.trainer.rollout_length = 0;
  i = c.Validate();
  REQUIRE(i);
  CHECK(i->field == "agent.policy.rollout.length");
}

}  // namespace sindyrl
