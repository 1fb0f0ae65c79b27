#pragma once
// Which instruction-set path the run-time dispatched kernels take: the NN layer kernel
// (nn/dense_kernel.hpp) and the planner's fused rollout kernel (planner/rollout_kernel.hpp).
// Each kernel is compiled once per path by per-file flags (the rest of the build stays
// baseline x86-64) and all of them follow the one choice made here, so a single switch forces
// a path for the whole process:
//
//   SINDYRL_KERNEL=baseline|avx2|avx512   (SINDYRL_NN_KERNEL, its former name, still works;
//                                          SINDYRL_KERNEL wins when both are set)
//
// A path the CPU (or the build) lacks, or an unknown name, falls back to the best one it has.
// "avx2" means AVX2 with FMA, "avx512" AVX-512F (which has both).

namespace sindyrl::nn {

enum class KernelIsa { kBaseline, kAvx2, kAvx512 };

const char* KernelIsaName(KernelIsa isa);  // "baseline", "avx2", "avx512"

bool KernelIsaAvailable(KernelIsa isa);
// The path chosen at start-up (the best available unless the environment says otherwise), or
// the latest SetActiveKernelIsa.
KernelIsa ActiveKernelIsa();
// Tests and benchmarks: choose the path for later calls (if available; returns whether it was).
// Not thread-safe against concurrent evaluations.
bool SetActiveKernelIsa(KernelIsa isa);

}  // namespace sindyrl::nn
