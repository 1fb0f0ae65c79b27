#include "nn/dense_kernel.hpp"

#include <atomic>
#include <cstdlib>
#include <string_view>

namespace sindyrl::nn {

namespace kernel_baseline {
void Dense(const DenseArgs& a);
}
#if defined(SINDYRL_NN_X86_KERNELS)
namespace kernel_avx2 {
void Dense(const DenseArgs& a);
}
namespace kernel_avx512 {
void Dense(const DenseArgs& a);
}
#endif

namespace {

bool CpuHas(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::kBaseline:
      return true;
    case KernelIsa::kAvx2:
#if defined(SINDYRL_NN_X86_KERNELS)
      return __builtin_cpu_supports("avx2");
#else
      return false;
#endif
    case KernelIsa::kAvx512:
#if defined(SINDYRL_NN_X86_KERNELS)
      // -mavx512f code also uses AVX2 (VEX) encodings for the narrow tails.
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx2");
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
#if defined(SINDYRL_NN_X86_KERNELS)
  __builtin_cpu_init();
#endif
  if (const char* env = std::getenv("SINDYRL_NN_KERNEL")) {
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

namespace {

bool Run(const DenseArgs& a, KernelIsa isa) {
  switch (isa) {
    case KernelIsa::kBaseline:
      kernel_baseline::Dense(a);
      return true;
#if defined(SINDYRL_NN_X86_KERNELS)
    case KernelIsa::kAvx2:
      kernel_avx2::Dense(a);
      return true;
    case KernelIsa::kAvx512:
      kernel_avx512::Dense(a);
      return true;
#else
    default:
      return false;
#endif
  }
  return false;
}

}  // namespace

bool DenseForward(const DenseArgs& a, KernelIsa isa) { return CpuHas(isa) && Run(a, isa); }

void DenseForward(const DenseArgs& a) { Run(a, ActiveKernelIsa()); }

}  // namespace sindyrl::nn
