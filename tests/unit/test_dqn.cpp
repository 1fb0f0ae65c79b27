// agent.kind "dqn": options, the action grid, ε schedule, observations, rewards, determinism,
// and learning a small deterministic task.

#include <catch2/catch.hpp>
#include <cmath>

#include "agent/dqn.hpp"
#include "core/error.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

// A 1-D point x' = x + dt·u, u ∈ [−1, 1], cost x²: drive it to the origin.
ControlProblem PointProblem() {
  ControlProblem p;
  p.dt = 0.1;
  p.u_low = Eigen::VectorXd::Constant(1, -1.0);
  p.u_high = Eigen::VectorXd::Constant(1, 1.0);
  CostTerm term;
  term.kind = CostTerm::Kind::kState;
  term.index = 0;
  term.target = 0.0;
  p.cost = Cost({term});
  return p;
}

Transition PointStep(const Eigen::VectorXd& x, double u, double t, double dt) {
  Transition tr;
  tr.x = x;
  tr.u = Eigen::VectorXd::Constant(1, u);
  tr.x_next = Eigen::VectorXd::Constant(1, std::clamp(x(0) + dt * u, -2.0, 2.0));
  tr.t = t;
  return tr;
}

// Episodes of 40 steps from x0 ~ U(−1, 1); returns the agent after `steps` transitions.
void TrainOnPoint(DqnAgent* agent, int steps, uint64_t seed) {
  Rng rng(seed);
  const double dt = 0.1;
  Eigen::VectorXd x(1);
  double t = 0.0;
  for (int k = 0; k < steps; ++k) {
    if (k % 40 == 0) {
      x(0) = rng.Uniform(-1, 1);
      t = 0.0;
    }
    const DqnAction a = agent->Act(x, t, false);
    const Transition tr = PointStep(x, a.u(0), t, dt);
    agent->Observe(tr);
    x = tr.x_next;
    t += dt;
  }
}

}  // namespace

TEST_CASE("DQN learns to drive a 1-D point to the origin", "[dqn]") {
  // 3000 transitions (75 episodes); ε reaches its floor after ~600 of them.
  DqnAgent agent(1, PointProblem(), DqnOptions{});
  TrainOnPoint(&agent, 3000, 1);
  const DqnStats s = agent.stats();
  CHECK(s.transitions == 3000);
  CHECK(s.buffer_size == 2000);
  CHECK(s.gradient_steps == 3000 - 31);  // one per transition from the 32nd on
  CHECK(s.target_syncs == s.gradient_steps / 100);
  CHECK(s.epsilon == 0.05);
  REQUIRE(s.loss.has_value());

  // Known answer: the best grid policy heads for the origin at full speed, then holds; holding
  // still costs 13 times as much from these starts. Over 10 agent seeds the learnt greedy
  // policy costs 1.01 to 1.46 times the optimum after this much training.
  double learnt = 0.0, best = 0.0;
  for (double x0 : {-1.0, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.0}) {
    Eigen::VectorXd x = Eigen::VectorXd::Constant(1, x0);
    double z = x0, t = 0.0;
    const DqnAction first = agent.Act(x, t, true);
    CAPTURE(x0, first.u(0));
    CHECK(first.source == "policy");
    CHECK(first.u(0) * x0 < 0);
    for (int k = 0; k < 30; ++k) {
      x = PointStep(x, agent.Act(x, t, true).u(0), t, 0.1).x_next;
      learnt += x(0) * x(0);
      z += 0.1 * std::clamp(std::round(-z / 0.1 / 0.2) * 0.2, -1.0, 1.0);
      best += z * z;
      t += 0.1;
    }
    CHECK(std::abs(x(0)) < 0.2);
  }
  CAPTURE(learnt, best);
  CHECK(best == Approx(8.635).epsilon(1e-3));
  CHECK(learnt < 1.6 * best);
}

TEST_CASE("DQN is deterministic for a seed", "[dqn]") {
  DqnOptions o;
  DqnAgent a(1, PointProblem(), o), b(1, PointProblem(), o);
  TrainOnPoint(&a, 300, 2);
  TrainOnPoint(&b, 300, 2);
  const Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 0.3);
  CHECK(a.QValues(x, 0.0) == b.QValues(x, 0.0));  // bit for bit
  CHECK(a.stats().loss == b.stats().loss);
  o.seed = 9;
  DqnAgent c(1, PointProblem(), o);
  TrainOnPoint(&c, 300, 2);
  CHECK((c.QValues(x, 0.0) - a.QValues(x, 0.0)).cwiseAbs().maxCoeff() > 1e-6);
}

TEST_CASE("DQN actions, exploration schedule and rewards", "[dqn]") {
  ControlProblem p = PointProblem();
  p.u_low(0) = -4;
  p.u_high(0) = 4;
  DqnAgent agent(1, p, DqnOptions{});
  REQUIRE(agent.action_grid().size() == 11);
  for (int i = 0; i < 11; ++i) CHECK(agent.action_grid()(i) == Approx(-4 + 0.8 * i).margin(1e-12));

  Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 0.5);
  // ε = 1 before any transition: every non-greedy action explores; greedy ones never do.
  for (int i = 0; i < 20; ++i) {
    const DqnAction a = agent.Act(x, 0.0, false);
    CHECK(a.source == "exploration");
    CHECK(a.epsilon == 1.0);
    CHECK(a.u(0) == agent.action_grid()(a.index));
    const DqnAction g = agent.Act(x, 0.0, true);
    CHECK(g.source == "policy");
    CHECK(g.epsilon == 0.0);
  }
  double expect = 1.0;
  for (int k = 1; k <= 700; ++k) {
    agent.Observe(PointStep(x, 0.3, 0.1 * k, 0.1));
    expect = std::max(0.05, expect * 0.995);
    if (k == 1 || k == 100 || k == 700) CHECK(agent.epsilon() == Approx(expect).epsilon(1e-12));
  }
  CHECK(agent.epsilon() == 0.05);  // 0.995^598 < 0.05
  CHECK(agent.stats().buffer_size == 700);

  // Reward = −ℓ(x_next, u, t + dt); here ℓ = x².
  const Transition tr = PointStep(x, 1.0, 0.0, 0.1);
  CHECK(agent.Reward(tr) == Approx(-0.6 * 0.6));
}

TEST_CASE("DQN replay keeps the most recent buffer_capacity transitions", "[dqn]") {
  DqnOptions o;
  o.buffer_capacity = 50;
  o.batch_size = 8;
  DqnAgent agent(1, PointProblem(), o);
  TrainOnPoint(&agent, 130, 3);
  CHECK(agent.stats().buffer_size == 50);
  CHECK(agent.stats().gradient_steps == 130 - 7);
}

TEST_CASE("DQN state+reference observation appends the reference and its rate", "[dqn]") {
  ControlProblem p;
  p.dt = 0.05;
  p.u_low = Eigen::VectorXd::Constant(1, -4.0);
  p.u_high = Eigen::VectorXd::Constant(1, 4.0);
  CostTerm track;
  track.kind = CostTerm::Kind::kStateReference;
  track.index = 0;
  track.reference.period = 10.0;
  CostTerm effort;
  effort.kind = CostTerm::Kind::kAction;
  effort.weight = 0.01;
  p.cost = Cost({track, effort});
  DqnOptions o;
  o.observation = DqnObservation::kStateReference;
  DqnAgent agent(2, p, o);
  CHECK(agent.observation_dim() == 4);
  CHECK(agent.network().input_dim() == 4);
  Eigen::VectorXd x(2);
  x << 0.2, -0.1;
  const double t = 2.0;
  const Eigen::VectorXd obs = agent.Observation(x, t);
  CHECK(obs(0) == 0.2);
  CHECK(obs(1) == -0.1);
  CHECK(obs(2) == Approx(std::sin(2 * M_PI * t / 10)));
  CHECK(obs(3) == Approx(2 * M_PI / 10 * std::cos(2 * M_PI * t / 10)));

  // The reward scores x_next against the reference at the time of x_next.
  Transition tr;
  tr.x = x;
  tr.u = Eigen::VectorXd::Constant(1, 2.0);
  tr.x_next = Eigen::Vector2d(0.5, 0.0);
  tr.t = t;
  const double r = std::sin(2 * M_PI * (t + 0.05) / 10);
  CHECK(agent.Reward(tr) == Approx(-((0.5 - r) * (0.5 - r) + 0.01 * 4.0)));

  CHECK(ParseDqnObservation("state+reference") == DqnObservation::kStateReference);
  CHECK(ParseDqnObservation(DqnObservationName(DqnObservation::kState)) == DqnObservation::kState);
  CHECK_FALSE(ParseDqnObservation("pixels").has_value());
  CHECK(ParseDqnLoss("huber") == DqnLoss::kHuber);
  CHECK(ParseDqnLoss(DqnLossName(DqnLoss::kSquared)) == DqnLoss::kSquared);
}

TEST_CASE("DQN refuses bad options, actions and transitions with the field named", "[dqn]") {
  CHECK_FALSE(DqnOptions{}.Validate());
  auto message = [](auto edit) {
    DqnOptions o;
    edit(&o);
    const Issue issue = o.Validate();
    return issue ? issue->Sentence() : std::string();
  };
  CHECK(message([](DqnOptions* o) { o->hidden = {}; }).starts_with("hidden "));
  CHECK(message([](DqnOptions* o) { o->hidden = {0}; }).starts_with("hidden[0] "));
  CHECK(message([](DqnOptions* o) { o->actions = 1; }).starts_with("actions "));
  CHECK(message([](DqnOptions* o) { o->epsilon_start = 1.5; }).starts_with("epsilon_start "));
  CHECK(message([](DqnOptions* o) { o->epsilon_min = 2; }).starts_with("epsilon_min "));
  CHECK(message([](DqnOptions* o) { o->epsilon_decay = 0; }).starts_with("epsilon_decay "));
  CHECK(message([](DqnOptions* o) { o->buffer_capacity = 0; }).starts_with("buffer_capacity "));
  CHECK(message([](DqnOptions* o) { o->gamma = 1.0; }).starts_with("gamma "));
  CHECK(message([](DqnOptions* o) { o->lr = -1; }).starts_with("lr "));
  CHECK(message([](DqnOptions* o) { o->batch_size = 5000; }).starts_with("batch_size "));
  CHECK(message([](DqnOptions* o) { o->target_sync = 0; }).starts_with("target_sync "));

  ControlProblem two = PointProblem();
  two.u_low = Eigen::VectorXd::Constant(2, -1.0);
  two.u_high = Eigen::VectorXd::Constant(2, 1.0);
  CHECK(test::InvalidMessage([&] {
          DqnAgent a(1, two, DqnOptions{});
        }).find("exactly one action; this session has 2") != std::string::npos);
  DqnOptions ref;
  ref.observation = DqnObservation::kStateReference;
  CHECK(
      test::InvalidMessage([&] { DqnAgent a(1, PointProblem(), ref); }).starts_with("observation"));

  DqnAgent agent(1, PointProblem(), DqnOptions{});
  Transition tr = PointStep(Eigen::VectorXd::Constant(1, 0.1), 0.5, 0.0, 0.1);
  tr.x_next = Eigen::VectorXd::Zero(2);
  CHECK(test::InvalidMessage([&] { agent.Observe(tr); }).starts_with("transition.x_next has 2"));
  tr = PointStep(Eigen::VectorXd::Constant(1, NAN), 0.5, 0.0, 0.1);
  CHECK(test::InvalidMessage([&] { agent.Observe(tr); }).starts_with("transition.x "));
  CHECK(test::InvalidMessage([&] {
          agent.Act(Eigen::VectorXd::Zero(3), 0.0, false);
        }).starts_with("x has 3"));
  CHECK(test::InvalidMessage([&] {
          agent.Act(Eigen::VectorXd::Zero(1), NAN, false);
        }).starts_with("t "));
  CHECK(agent.stats().transitions == 0);

  // A batch is checked whole before any of it is stored.
  std::vector<Transition> batch;
  for (int i = 0; i < 4; ++i)
    batch.push_back(PointStep(Eigen::VectorXd::Constant(1, 0.1 * i), 0.5, 0.1 * i, 0.1));
  batch[2].u = Eigen::VectorXd::Constant(1, INFINITY);
  CHECK(test::InvalidMessage([&] { agent.Observe(batch); }).starts_with("transitions[2].u "));
  CHECK(agent.stats().transitions == 0);
  batch[2].u(0) = 1e300;  // finite, far off the grid: stored as the nearest grid action
  agent.Observe(batch);
  CHECK(agent.stats().transitions == 4);
  CHECK(agent.epsilon() == Approx(std::pow(0.995, 4)));
}

}  // namespace sindyrl
