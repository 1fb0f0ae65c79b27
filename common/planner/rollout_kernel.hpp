#pragma once
// The fused rollout kernel for sparse models: for a block of rows, every step's actions, the
// stage cost, the model (only the library terms Ξ uses, only its nonzeros), the integration step
// and the unit-circle projection in one pass, with the block's values kept in a small slot
// buffer (structure of arrays: one vector per slot and 8·lanes rows) that stays in L1. Also the
// planners' vectorised draws (Philox4x32-10, core/philox.hpp). The same source
// (rollout_kernel_impl.inc) is compiled for baseline x86-64 (SSE2), AVX2 + FMA and AVX-512F and
// picked at run time (nn/kernel_isa.hpp), so the default build stays portable.
//
// Only plain records cross into the per-ISA files; rollout.cpp builds them from the model and
// the problem (rollout_kernel.cpp) and splits the rows into blocks of at most kBlockRows.
//
// Vector math (SLEEF 3.5, each lane computed independently of the others):
//   atan2 (the angle cost)              Sleef_atan2d*_u35   ≤ 3.5 ulp
//   sin, cos (library factors)          Sleef_{sin,cos,sincos}d*_u10   ≤ 1 ulp
//   sqrt (projection)                   Sleef_sqrtd*_u05   correctly rounded
//   hypot (projection, far from 1)      Sleef_hypotd*_u05   ≤ 0.5001 ulp
//   rint (angle wrap)                   Sleef_rintd*   exact
//   log, sincospi (Box-Muller normals)  Sleef_logf*_u35, Sleef_sincospif*_u35   ≤ 3.5 ulp of
//                                       float: the normals are computed in float (sampling
//                                       noise needs no more) from 23-bit uniforms
// tests/unit/test_rollout_kernel.cpp checks these bounds on the ranges the kernel feeds them.
//
// Every row's result depends on that row's inputs alone (lane-wise operations only, a partial
// block padded with copies of its last row), so it is the same whichever block, thread or lane
// computes it: plans do not depend on the thread count. Paths differ from each other in the last
// bits (FMA, and SLEEF's per-ISA code); docs/design.md states the tolerance the tests hold them to.

#include <cstdint>

#include "model/sparse_ops.hpp"

namespace sindyrl::rollout {

// A work block: at most this many rows (every path's register block divides it).
constexpr int kBlockRows = 64;

enum class Step : int32_t { kEuler, kRk4, kDiscrete };

// One model's straight-line program (a SparseProgram's arrays).
struct KernelProgram {
  const SparseOp* ops = nullptr;
  int32_t num_ops = 0;
  const SparseOutput* outputs = nullptr;  // nx of them
  const SparseNonzero* nonzeros = nullptr;
};

struct KernelCost {
  enum Kind : int32_t { kState, kReference, kAngle, kAction };
  Kind kind = kState;
  int32_t a = 0;  // slot: the state (state, reference), the cos (angle), the action (action)
  int32_t b = 0;  // angle: the sin slot; reference: its row of KernelArgs::references
  double target = 0.0;
  double weight = 0.0;
};

// Draws for rows [row_begin, row_begin + rows) of a planner's action tape: draw d (d = k·nu + j)
// of row r at out[d·ld + r]. Uniform: lo[j] + span[j]·u, u = WordToOpenUnit(w). Normal:
// clamp(mean[d] + stddev[d]·z, lo[j], hi[j]) with z Box-Muller in float of words (w0, w1) →
// draws (4g, 4g + 1) as (r·cos 2πu₂, r·sin 2πu₂), r = √(−2 ln u₁), u = WordToOpenUnitF(w), and
// (w2, w3) → (4g + 2, 4g + 3); with mean_row0, row 0 is mean[d] itself.
struct DrawArgs {
  uint32_t key[2] = {0, 0};
  uint32_t plan = 0, word3 = 0;
  int64_t row_begin = 0, rows = 0;
  int32_t draws = 0, nu = 0;
  const double* lo = nullptr;
  const double* hi = nullptr;
  const double* span = nullptr;  // uniform: hi − lo
  const double* mean = nullptr;  // normal: per draw d
  const double* stddev = nullptr;
  bool mean_row0 = false;
  double* out = nullptr;
  int64_t ld = 0;
};

struct KernelArgs {
  int32_t nx = 0, nu = 0;
  int32_t horizon = 0;     // actions per row
  bool last_step = false;  // also step after the last action (Rollout) rather than stop there
  bool score = true;       // accumulate the cost (Rollout does not)
  Step step = Step::kEuler;
  double dt = 0.0;
  const double* x0 = nullptr;

  // Slots per block: the programs' (variables and temporaries) up to slot_base, then the
  // kernel's own: derivatives (nx), RK4's saved state and stages (5·nx), M's entries (nv²),
  // cost, check.
  int32_t slots = 0;
  int32_t slot_base = 0;

  // programs[m]: the model for block member m ≥ 0 (a single model is member 0).
  const KernelProgram* programs = nullptr;
  // Member −1 (drawn per row and step, ts1): the union program with coefficients from table,
  // member m's (state i, term j) at table[m·table_stride + i·features + j].
  KernelProgram gather;
  const double* table = nullptr;
  int64_t table_stride = 0;
  int32_t features = 0;
  int32_t members = 0;
  uint32_t draw_key[2] = {0, 0};  // the member draws' stream (core/philox.hpp)
  uint32_t draw_plan = 0, draw_word3 = 0;

  // A mass-matrix model (SparseProgram::nv > 0, every program of the call alike): the
  // programs' outputs nx … nx + nv² − 1 are M's entries, evaluated into slots mass_base …, and
  // the velocity states' derivatives become M⁻¹·r (Cramer's rule, nv ≤ 3). table_stride then
  // counts nx + nv² outputs per member.
  int32_t nv = 0;
  const int32_t* velocities = nullptr;
  int32_t mass_base = 0;

  const int32_t* angles = nullptr;  // pairs (cos slot, sin slot)
  int32_t num_angles = 0;

  const KernelCost* cost = nullptr;
  int32_t num_cost = 0;
  const double* references = nullptr;  // row r, step k at references[r·horizon + k]

  // Action j of candidate c at step k: actions[k][j·ld + c].
  const double* const* actions = nullptr;
  int64_t ld = 0;
  // Draws made inside the rollout (one copy of the candidates): each block draws its rows'
  // actions as `draw` says (normal: CEM's, else uniform) just before it uses them and writes them
  // to the tape draw->out, the same bits as the separate pass, which leaves its work to overlap
  // with the rollout's divisions. nullptr: read the actions above.
  const DrawArgs* draw = nullptr;
  bool draw_normal = false;

  // Optional: output row r's state after its last action (one step past the scored states
  // unless last_step) at terminal[i·terminal_ld + r], a terminal cost's input; that state
  // counts in the finiteness check.
  double* terminal = nullptr;
  int64_t terminal_ld = 0;
  double* costs = nullptr;   // per output row; +∞ where a state or the cost turned non-finite
  double* states = nullptr;  // optional: output row r's state i after s steps at
                             // states[(r·(steps + 1) + s)·nx + i], s = 0 … steps
};

// Rows [candidate, candidate + rows) through member `member` (−1: drawn), written to output
// rows from out_row; drawn members use counter rows from draw_row.
struct KernelBlock {
  int32_t member = 0;
  int32_t rows = 0;  // 1 … kBlockRows
  int64_t candidate = 0;
  int64_t out_row = 0;
  int64_t draw_row = 0;
};

// The vector functions alone, for the accuracy tests: out[i] = f(x[i], y[i]) (sincos, sincospi:
// sin into out, cos into out2).
enum class MathFunction : int32_t {
  kAtan2,
  kSin,
  kCos,
  kSinCos,
  kSqrt,
  kHypot,
  kRint,
  kLogF,      // in float: x rounded to float, the result widened
  kSinCosPiF  // in float
};

struct IsaKernels {
  // scratch: KernelArgs::slots · kBlockRows doubles, 64-byte aligned.
  void (*run)(const KernelArgs& args, const KernelBlock* blocks, int count, double* scratch);
  void (*uniform)(const DrawArgs& args);
  void (*normal)(const DrawArgs& args);
  void (*math)(MathFunction f, const double* x, const double* y, double* out, double* out2,
               int64_t n);
};

}  // namespace sindyrl::rollout
