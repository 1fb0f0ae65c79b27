// SessionActivity, the session's hook for watchers (the daemon's event streams): what a push,
// a fit, a restore and a close report, that waiters wake on changes and see the latest state
// (coalesced), and the act latency window.

#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <thread>

#include "session/session.hpp"

namespace sindyrl {
namespace {

using Clock = std::chrono::steady_clock;

// ṗ = v, v̇ = u on a linear library; manual refits unless `every` is set.
SessionConfig LinearConfig(int64_t every = 0) {
  SessionConfig c;
  c.name = "linear";
  c.state_names = {"p", "v"};
  c.action_names = {"u"};
  c.dt = 0.1;
  c.u_low = Eigen::VectorXd::Constant(1, -1.0);
  c.u_high = Eigen::VectorXd::Constant(1, 1.0);
  c.model.library.polynomial_degree = 1;
  c.refit.every = every;
  c.refit.window = 0;
  c.refit.min_samples = 0;
  c.planner.horizon = 5;
  c.planner.population = 16;
  CostTerm p;
  p.index = 0;
  p.target = 1.0;
  c.cost = Cost({p});
  return c;
}

std::vector<Transition> Batch(int n, int offset = 0) {
  std::vector<Transition> out;
  for (int i = 0; i < n; ++i) {
    const double p = std::sin(0.7 * (i + offset)), v = std::cos(1.3 * (i + offset));
    const double u = std::sin(0.31 * (i + offset) + 1.0);
    Transition t;
    t.x = Eigen::Vector2d(p, v);
    t.u = Eigen::VectorXd::Constant(1, u);
    t.x_next = Eigen::Vector2d(p + 0.1 * v, v + 0.1 * u);
    out.push_back(t);
  }
  return out;
}

void Push(Session& s, int n, int offset = 0) {
  s.AddTransitions(Batch(n, offset), std::vector<bool>(static_cast<size_t>(n), false));
}

double Now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

TEST_CASE("activity: pushes and fits are reported with the session's counters", "[activity]") {
  Session s("a", LinearConfig(), 0.0);
  const ActivityState start = s.activity().Latest();
  CHECK(start.sequence == 0);
  CHECK(start.total_pushed == 0);
  CHECK(start.model_version == 0);
  CHECK(start.refit_at == 0);
  CHECK_FALSE(start.closed);

  Push(s, 10);
  ActivityState a = s.activity().Latest();
  CHECK(a.sequence == 1);
  CHECK(a.total_pushed == 10);
  CHECK(a.buffer_size == 10);
  CHECK(a.model_version == 0);

  const double before = Now();
  s.Refit();
  a = s.activity().Latest();
  CHECK(a.sequence == 2);
  CHECK(a.model_version == 1);
  CHECK(a.model_version == s.model_version());
  CHECK(a.refit_at >= before - 1e-3);
  CHECK(a.refit_at <= Now() + 1e-3);
}

TEST_CASE("activity: an automatic refit reports the store, then the model", "[activity]") {
  Session s("a", LinearConfig(5), 0.0);
  Push(s, 5);
  const ActivityState a = s.activity().Latest();
  CHECK(a.sequence == 2);  // transitions stored, model published
  CHECK(a.total_pushed == 5);
  CHECK(a.model_version == 1);
}

TEST_CASE("activity: the buffer size stops at capacity, the total goes on", "[activity]") {
  SessionConfig c = LinearConfig();
  c.buffer_capacity = 8;
  Session s("a", c, 0.0);
  Push(s, 6);
  Push(s, 6, 6);
  const ActivityState a = s.activity().Latest();
  CHECK(a.total_pushed == 12);
  CHECK(a.buffer_size == 8);
}

TEST_CASE("activity: a refused push reports nothing", "[activity]") {
  Session s("a", LinearConfig(), 0.0);
  std::vector<Transition> bad = Batch(2);
  bad[1].x = Eigen::Vector3d(0, 0, 0);
  CHECK_THROWS(s.AddTransitions(bad, {false, false}));
  CHECK(s.activity().Latest().sequence == 0);
}

TEST_CASE("activity: a restored session starts at its stored counters", "[activity]") {
  Session original("a", LinearConfig(), 0.0);
  Push(original, 12);
  original.Refit();
  Push(original, 3, 12);
  original.Refit();

  Session restored("a", LinearConfig(), 0.0);
  SessionRestore state;
  const TransitionPage page = original.ReadTransitions(0, 100);
  for (const Transition& t : page.transitions) {
    for (const Eigen::VectorXd* v : {&t.x, &t.u, &t.x_next}) {
      state.rows.insert(state.rows.end(), v->data(), v->data() + v->size());
    }
    state.rows.push_back(t.t);
  }
  state.total_pushed = page.total_pushed;
  state.history = original.history();
  restored.Restore(std::move(state));
  const ActivityState a = restored.activity().Latest();
  CHECK(a.total_pushed == 15);
  CHECK(a.buffer_size == 15);
  CHECK(a.model_version == 2);
  CHECK(a.refit_at == 0);  // not published by this process
  CHECK(a.sequence == 0);  // not a change
}

TEST_CASE("activity: a waiter wakes on a change and times out without one", "[activity]") {
  Session s("a", LinearConfig(), 0.0);
  const SessionActivity& activity = s.activity();

  // No change: back at the deadline with the same state.
  const Clock::time_point t0 = Clock::now();
  const ActivityState same = activity.WaitForChange(0, t0 + std::chrono::milliseconds(50));
  CHECK(same.sequence == 0);
  CHECK(Clock::now() - t0 >= std::chrono::milliseconds(50));

  // A change already there: back at once.
  Push(s, 3);
  CHECK(activity.WaitForChange(0, Clock::now() + std::chrono::hours(1)).total_pushed == 3);

  // A change while waiting: woken by it, long before the deadline.
  std::atomic<bool> woke{false};
  ActivityState seen;
  std::thread waiter([&] {
    seen = activity.WaitForChange(1, Clock::now() + std::chrono::seconds(30));
    woke = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  CHECK_FALSE(woke);
  Push(s, 2, 3);
  waiter.join();
  CHECK(seen.sequence == 2);
  CHECK(seen.total_pushed == 5);
}

TEST_CASE("activity: a slow watcher gets the latest state, not every change", "[activity]") {
  Session s("a", LinearConfig(), 0.0);
  // Ten pushes while nobody looks: one look sees the tenth.
  for (int i = 0; i < 10; ++i) Push(s, 2, 2 * i);
  const ActivityState a = s.activity().WaitForChange(0, Clock::now());
  CHECK(a.sequence == 10);
  CHECK(a.total_pushed == 20);
}

TEST_CASE("activity: close wakes every waiter and is reported once", "[activity]") {
  Session s("a", LinearConfig(), 0.0);
  const SessionActivity& activity = s.activity();
  std::vector<std::thread> waiters;
  std::atomic<int> closed{0};
  for (int i = 0; i < 3; ++i) {
    waiters.emplace_back([&] {
      if (activity.WaitForChange(0, Clock::now() + std::chrono::seconds(30)).closed) ++closed;
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  s.activity().Close();
  s.activity().Close();
  for (auto& t : waiters) t.join();
  CHECK(closed == 3);
  CHECK(activity.Latest().sequence == 1);
}

TEST_CASE("activity: act latency is the latest, the recent mean and the recent max", "[activity]") {
  SessionActivity activity;
  CHECK(activity.act_latency().count == 0);
  activity.ActTimed(0.002);
  activity.ActTimed(0.004);
  ActLatency l = activity.act_latency();
  CHECK(l.count == 2);
  CHECK(l.last == 0.004);
  CHECK(l.recent == Approx(0.003));
  CHECK(l.recent_max == 0.004);
  // The window keeps the latest kRecentActs: the early slow one drops out.
  activity.ActTimed(1.0);
  for (int i = 0; i < SessionActivity::kRecentActs; ++i) activity.ActTimed(0.001);
  l = activity.act_latency();
  CHECK(l.count == 3 + SessionActivity::kRecentActs);
  CHECK(l.last == 0.001);
  CHECK(l.recent == Approx(0.001));
  CHECK(l.recent_max == 0.001);
  // Acting is not a change a watcher wakes for.
  CHECK(activity.Latest().sequence == 0);
}

}  // namespace
}  // namespace sindyrl
