#pragma once
// Iterative LQR with box-constrained actions (control-limited DDP: Tassa, Mansard and Todorov,
// 2014), over the planners' rollout and cost. Each plan starts from a nominal sequence ū (the
// previous plan shifted one step with its last action repeated, as actions or, with warm_start
// policy, as its local policy ū + K·(x − x̄) rolled from the new state; at first zeros clipped
// into the bounds, or random shooting's best), rolls it exactly as predict does (Rollout), and
// then per iteration:
//   - linearizes the step and the stage cost along (x̄, ū) exactly (LinearizeTrajectory);
//   - runs the backward pass from V = 0 (the cost has no terminal term), each step's feedforward
//     k_t from a box QP in δu (bounds − ū_t) by projected Newton, the feedback K_t on the QP's
//     free actions only (a clamped action gets no feedback); Q_uu + μI must be positive
//     definite, else μ grows and the pass starts again;
//   - rolls the closed loop u_t = clip(ū_t + α·k_t + K_t·(x_t − x̄_t)) for every step size α at
//     once, scores the resulting sequences with the planners' own evaluation and keeps the
//     cheapest if it is cheaper than the nominal (so the nominal's cost never rises).
// The nominal after the last iteration is the plan; its states and the last gains are returned.

#include <memory>

#include "planner/planner.hpp"

namespace sindyrl {

// options.kind must be kIlqr; options.Validate() must pass.
std::unique_ptr<Planner> MakeIlqrPlanner(const PlannerOptions& options);

// min ½·xᵀHx + gᵀx subject to lower ≤ x ≤ upper, by projected Newton from x0 (clipped). H must be
// positive definite on the free set; false if its Cholesky factorization fails. `free` marks the
// actions that are not clamped at the answer.
struct BoxQpResult {
  Eigen::VectorXd x;
  std::vector<bool> free;
  bool ok = false;
};
BoxQpResult SolveBoxQp(const Eigen::MatrixXd& h, const Eigen::VectorXd& g,
                       const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                       const Eigen::VectorXd& x0);

}  // namespace sindyrl
