#include "nn/kernel_isa.hpp"

#include <atomic>
#include <cstdlib>
#include <string_view>

namespace sindyrl::nn {
namespace {

bool CpuHas(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::kBaseline:
      return true;
    case KernelIsa::kAvx2:
#if defined(SINDYRL_X86_KERNELS)
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
      return false;
#endif
    case KernelIsa::kAvx512:
#if defined(SINDYRL_X86_KERNELS)
      // -mavx512f code also uses AVX2 and FMA (VEX) encodings for the narrow parts.
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx2") &&
             __builtin_cpu_supports("fma");
#else
      return false;
#endif
  }
  return false;
}

KernelIsa Best() {
  for (KernelIsa isa : {KernelIsa::kAvx512, KernelIsa::kAvx2}) {
    if (CpuHas(isa)) return isa;
  }
  return KernelIsa::kBaseline;
}

KernelIsa Initial() {
#if defined(SINDYRL_X86_KERNELS)
  __builtin_cpu_init();
#endif
  const char* env = std::getenv("SINDYRL_KERNEL");
  if (env == nullptr || *env == '\0') env = std::getenv("SINDYRL_NN_KERNEL");
  if (env != nullptr) {
    for (KernelIsa isa : {KernelIsa::kBaseline, KernelIsa::kAvx2, KernelIsa::kAvx512}) {
      if (std::string_view(env) == KernelIsaName(isa) && CpuHas(isa)) return isa;
    }
  }
  return Best();
}

std::atomic<KernelIsa>& Active() {
  static std::atomic<KernelIsa> active{Initial()};
  return active;
}

}  // namespace

const char* KernelIsaName(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::kBaseline:
      return "baseline";
    case KernelIsa::kAvx2:
      return "avx2";
    case KernelIsa::kAvx512:
      return "avx512";
  }
  return "baseline";
}

bool KernelIsaAvailable(KernelIsa isa) { return CpuHas(isa); }

KernelIsa ActiveKernelIsa() { return Active().load(std::memory_order_relaxed); }

bool SetActiveKernelIsa(KernelIsa isa) {
  if (!CpuHas(isa)) return false;
  Active().store(isa, std::memory_order_relaxed);
  return true;
}

}  // namespace sindyrl::nn
