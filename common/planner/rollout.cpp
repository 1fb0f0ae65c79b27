#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <thread>

#include "planner/planner.hpp"

namespace sindyrl {

struct RolloutSplit {
  std::vector<Eigen::MatrixXd> head, tail;  // each step's actions, split by rows
  Eigen::VectorXd head_costs, tail_costs;
  RolloutWorkspace tail_ws;
  int backoff = 0;  // one-thread evaluations left before trying two again
};

namespace {

std::atomic<int> g_rollout_threads{0};
constexpr double kSplitSeconds = 1e-3;
constexpr Eigen::Index kMinSplitRows = 64;  // per half
// Two threads must beat one by this factor, else (the other core is busy) stay on one for a
// while: on a loaded machine the split waits for the slower half.
constexpr double kSplitGain = 0.8;
constexpr int kBackoff = 32;

}  // namespace

void SetRolloutThreads(int threads) { g_rollout_threads = threads; }
int RolloutThreads() { return g_rollout_threads; }

void ProjectAngles(const std::vector<AnglePair>& angles, Eigen::MatrixXd* x) {
  for (const AnglePair& a : angles) {
    auto c = x->col(a.cos_index);
    auto s = x->col(a.sin_index);
    for (Eigen::Index i = 0; i < x->rows(); ++i) {
      const double r = std::hypot(c(i), s(i));
      // A state at the origin has no angle; leave it (the cost reads atan2(0, 0) = 0).
      if (r > 0) {
        c(i) /= r;
        s(i) /= r;
      }
    }
  }
}

namespace {

void EvaluateOnOneThread(const DynamicsModel& model, const ControlProblem& problem,
                         const Eigen::VectorXd& x0, double t0,
                         const std::vector<Eigen::MatrixXd>& actions, Eigen::VectorXd* costs,
                         RolloutWorkspace* ws) {
  const Eigen::Index n = actions.empty() ? 0 : actions[0].rows();
  costs->setZero(n);
  ws->x = x0.transpose().replicate(n, 1);
  for (size_t k = 0; k < actions.size(); ++k) {
    const double t = t0 + static_cast<double>(k) * problem.dt;
    problem.cost.Accumulate(ws->x, actions[k], t, costs);
    if (k + 1 == actions.size()) break;  // the state after the last action is not scored
    model.Derivative(ws->x, actions[k], t, &ws->xdot, &ws->model);
    ws->x += problem.dt * ws->xdot;
    ProjectAngles(problem.angles, &ws->x);
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite((*costs)(i))) (*costs)(i) = std::numeric_limits<double>::infinity();
  }
}

}  // namespace

void EvaluateSequences(const DynamicsModel& model, const ControlProblem& problem,
                       const Eigen::VectorXd& x0, double t0,
                       const std::vector<Eigen::MatrixXd>& actions, Eigen::VectorXd* costs,
                       RolloutWorkspace* ws) {
  using Clock = std::chrono::steady_clock;
  const Eigen::Index n = actions.empty() ? 0 : actions[0].rows();
  const int threads = g_rollout_threads;
  bool split = n >= 2 * kMinSplitRows && threads != 1 &&
               (threads == 2 ||
                (ws->last_seconds >= kSplitSeconds && std::thread::hardware_concurrency() >= 2));
  if (split && threads != 2 && ws->split && ws->split->backoff > 0) {
    --ws->split->backoff;
    split = false;
  }
  const auto start = Clock::now();
  if (!split) {
    EvaluateOnOneThread(model, problem, x0, t0, actions, costs, ws);
    ws->last_seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return;
  }
  if (!ws->split) ws->split = std::make_shared<RolloutSplit>();
  RolloutSplit& s = *ws->split;
  const Eigen::Index m = (n / 2) & ~Eigen::Index{7};
  s.head.resize(actions.size());
  s.tail.resize(actions.size());
  for (size_t k = 0; k < actions.size(); ++k) {
    s.head[k] = actions[k].topRows(m);
    s.tail[k] = actions[k].bottomRows(n - m);
  }
  std::exception_ptr failure;
  std::thread worker([&] {
    try {
      EvaluateOnOneThread(model, problem, x0, t0, s.tail, &s.tail_costs, &s.tail_ws);
    } catch (...) {
      failure = std::current_exception();
    }
  });
  try {
    EvaluateOnOneThread(model, problem, x0, t0, s.head, &s.head_costs, ws);
  } catch (...) {
    worker.join();
    throw;
  }
  worker.join();
  if (failure) std::rethrow_exception(failure);
  costs->resize(n);
  costs->head(m) = s.head_costs;
  costs->tail(n - m) = s.tail_costs;
  // last_seconds keeps the one-thread time; compare against it.
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (seconds > kSplitGain * ws->last_seconds) s.backoff = kBackoff;
}

Eigen::MatrixXd Rollout(const DynamicsModel& model, const ControlProblem& problem,
                        const Eigen::VectorXd& x0, double t0, const Eigen::MatrixXd& u) {
  Eigen::MatrixXd states(u.rows() + 1, x0.size());
  states.row(0) = x0.transpose();
  Eigen::MatrixXd x = x0.transpose(), xdot;
  ModelScratch scratch;
  for (Eigen::Index k = 0; k < u.rows(); ++k) {
    const double t = t0 + static_cast<double>(k) * problem.dt;
    model.Derivative(x, Eigen::MatrixXd(u.row(k)), t, &xdot, &scratch);
    x += problem.dt * xdot;
    ProjectAngles(problem.angles, &x);
    states.row(k + 1) = x;
  }
  return states;
}

}  // namespace sindyrl
