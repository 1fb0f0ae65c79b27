#include <cmath>
#include <limits>

#include "planner/planner.hpp"

namespace sindyrl {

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

void EvaluateSequences(const DynamicsModel& model, const ControlProblem& problem,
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
