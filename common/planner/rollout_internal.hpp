#pragma once
// The planners' side of the kernels (not for the server or the client): the per-ISA tables, and
// the draws that fill an ActionTape, row chunks spread over the worker threads.

#include <Eigen/Dense>

#include "core/philox.hpp"
#include "nn/kernel_isa.hpp"
#include "planner/planner.hpp"
#include "planner/rollout_kernel.hpp"

namespace sindyrl {

// The kernels compiled for isa; baseline's if this build or CPU does not have it.
const rollout::IsaKernels& KernelsFor(nn::KernelIsa isa);

// The threads an evaluation of `work` row-steps may use (RolloutThreads, or `threads` if > 0):
// auto spreads only work of at least `auto_min` row-steps.
int RolloutThreadsFor(double work, double auto_min, int threads);

// Random shooting: uniform actions in the problem's bounds for every row of *tape (already
// sized), from stream s (purpose kUniformAction).
void DrawUniform(const DrawStream& s, const ControlProblem& problem, ActionTape* tape,
                 nn::KernelIsa isa, int threads = 0);
// CEM: clamp(mean + stddev·z) per (step, action) (horizon × nu), row 0 the mean itself.
void DrawNormal(const DrawStream& s, const Eigen::MatrixXd& mean, const Eigen::MatrixXd& stddev,
                const ControlProblem& problem, ActionTape* tape, nn::KernelIsa isa,
                int threads = 0);

// How a planner's candidates are drawn into its tape: uniform in the bounds, or clamp(mean +
// stddev·z) (mean and stddev horizon × nu).
struct TapeDraws {
  DrawStream stream;
  const Eigen::MatrixXd* mean = nullptr;  // set: normal (CEM); else uniform
  const Eigen::MatrixXd* stddev = nullptr;
};

// The kernels' record of `draws` into *tape; the arrays it points to live in *storage.
struct DrawStorage {
  Eigen::VectorXd span;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> mean, stddev;
};
rollout::DrawArgs MakeDrawArgs(const TapeDraws& draws, const ControlProblem& problem,
                               ActionTape* tape, DrawStorage* storage);

// costs(i) += terminal(states row i), +∞ where the sum is not finite: a guide's terminal cost
// on a planner's sequences (Planner::Guide), states as EvaluateBatch's terminal output and
// costs its copy costs in the same order. scratch receives the terminal costs.
void AddTerminalCosts(const TerminalCost& terminal, const Eigen::MatrixXd& states,
                      Eigen::Ref<Eigen::VectorXd> costs, Eigen::VectorXd* scratch);

// Draws *tape (already sized) as `draws` says and evaluates the batch on it. With one copy of
// the candidates on the kernel path the draws are made inside the rollout, block by block just
// before their actions are used, so the sampling overlaps the rollout's divisions; otherwise the
// tape is drawn first. The tape and the costs are the same bits either way.
void DrawAndEvaluate(const DynamicsModel& model, const ControlProblem& problem,
                     const Eigen::VectorXd& x0, double t0, const TapeDraws& draws, ActionTape* tape,
                     const RolloutBatch& batch, const RolloutOptions& options,
                     Eigen::MatrixXd* costs, RolloutWorkspace* workspace,
                     Eigen::MatrixXd* terminal = nullptr);

}  // namespace sindyrl
