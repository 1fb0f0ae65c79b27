// The per-ISA kernel tables and the draws into an ActionTape.

#include <algorithm>
#include <vector>

#include "core/error.hpp"
#include "planner/parallel.hpp"
#include "planner/rollout_internal.hpp"

namespace sindyrl {

namespace rollout {
namespace kernel_baseline {
extern const IsaKernels kKernels;
}
#if defined(SINDYRL_X86_KERNELS)
namespace kernel_avx2 {
extern const IsaKernels kKernels;
}
namespace kernel_avx512 {
extern const IsaKernels kKernels;
}
#endif
}  // namespace rollout

const rollout::IsaKernels& KernelsFor(nn::KernelIsa isa) {
  if (!nn::KernelIsaAvailable(isa)) isa = nn::KernelIsa::kBaseline;
  switch (isa) {
#if defined(SINDYRL_X86_KERNELS)
    case nn::KernelIsa::kAvx512:
      return rollout::kernel_avx512::kKernels;
    case nn::KernelIsa::kAvx2:
      return rollout::kernel_avx2::kKernels;
#endif
    default:
      return rollout::kernel_baseline::kKernels;
  }
}

namespace {

// Rows per work item of the draws (whole kernel blocks, so no item splits a vector).
constexpr Eigen::Index kDrawRows = 4 * rollout::kBlockRows;
// Draws are ~1 ns each; hand over to the second core from this many.
constexpr double kDrawAutoMin = 16384;

void CheckTape(const ControlProblem& problem, const ActionTape& tape) {
  if (problem.u_low.size() != tape.nu() || problem.u_high.size() != tape.nu()) {
    throw Error(ErrorCode::kInternal, "planner draws: the bounds do not match the tape");
  }
}

void DrawRows(rollout::DrawArgs args, void (*fill)(const rollout::DrawArgs&), Eigen::Index rows,
              int threads) {
  const int items = static_cast<int>((rows + kDrawRows - 1) / kDrawRows);
  ParallelFor(items, threads, [&](int item, int) {
    rollout::DrawArgs a = args;
    a.row_begin = item * kDrawRows;
    a.rows = std::min<Eigen::Index>(kDrawRows, rows - a.row_begin);
    fill(a);
  });
}

}  // namespace

rollout::DrawArgs MakeDrawArgs(const TapeDraws& draws, const ControlProblem& problem,
                               ActionTape* tape, DrawStorage* storage) {
  CheckTape(problem, *tape);
  rollout::DrawArgs a;
  const PhiloxKey key = draws.stream.Key();
  a.key[0] = key[0];
  a.key[1] = key[1];
  a.plan = draws.stream.plan;
  a.word3 = draws.stream.Word3();
  a.rows = tape->rows();
  a.draws = tape->horizon() * tape->nu();
  a.nu = tape->nu();
  a.out = tape->draw(0);
  a.ld = tape->ld();
  a.lo = problem.u_low.data();
  a.hi = problem.u_high.data();
  if (draws.mean == nullptr) {
    storage->span = problem.u_high - problem.u_low;
    a.span = storage->span.data();
    return a;
  }
  if (draws.mean->rows() != tape->horizon() || draws.mean->cols() != tape->nu() ||
      draws.stddev == nullptr || draws.stddev->rows() != draws.mean->rows() ||
      draws.stddev->cols() != draws.mean->cols()) {
    throw Error(ErrorCode::kInternal, "planner draws: mean and std must be horizon × nu");
  }
  // Per draw d = k·nu + j: row-major (horizon × nu).
  storage->mean = *draws.mean;
  storage->stddev = *draws.stddev;
  a.mean = storage->mean.data();
  a.stddev = storage->stddev.data();
  a.mean_row0 = true;
  return a;
}

void DrawUniform(const DrawStream& s, const ControlProblem& problem, ActionTape* tape,
                 nn::KernelIsa isa, int threads) {
  DrawStorage storage;
  const rollout::DrawArgs a = MakeDrawArgs({s, nullptr, nullptr}, problem, tape, &storage);
  if (tape->rows() == 0 || a.draws == 0) return;
  const double draws = static_cast<double>(tape->rows()) * a.draws;
  DrawRows(a, KernelsFor(isa).uniform, tape->rows(),
           RolloutThreadsFor(draws, kDrawAutoMin, threads));
}

void DrawNormal(const DrawStream& s, const Eigen::MatrixXd& mean, const Eigen::MatrixXd& stddev,
                const ControlProblem& problem, ActionTape* tape, nn::KernelIsa isa, int threads) {
  DrawStorage storage;
  const rollout::DrawArgs a = MakeDrawArgs({s, &mean, &stddev}, problem, tape, &storage);
  if (tape->rows() == 0 || a.draws == 0) return;
  const double draws = static_cast<double>(tape->rows()) * a.draws;
  DrawRows(a, KernelsFor(isa).normal, tape->rows(),
           RolloutThreadsFor(draws, kDrawAutoMin, threads));
}

}  // namespace sindyrl
