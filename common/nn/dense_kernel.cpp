#include "nn/dense_kernel.hpp"

namespace sindyrl::nn {

namespace kernel_baseline {
void Dense(const DenseArgs& a);
}
#if defined(SINDYRL_X86_KERNELS)
namespace kernel_avx2 {
void Dense(const DenseArgs& a);
}
namespace kernel_avx512 {
void Dense(const DenseArgs& a);
}
#endif

namespace {

bool Run(const DenseArgs& a, KernelIsa isa) {
  switch (isa) {
    case KernelIsa::kBaseline:
      kernel_baseline::Dense(a);
      return true;
#if defined(SINDYRL_X86_KERNELS)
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

bool DenseForward(const DenseArgs& a, KernelIsa isa) {
  return KernelIsaAvailable(isa) && Run(a, isa);
}

void DenseForward(const DenseArgs& a) { Run(a, ActiveKernelIsa()); }

}  // namespace sindyrl::nn
