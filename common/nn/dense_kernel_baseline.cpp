// The dense layer kernel for baseline x86-64 (SSE2, 4 floats per vector), the path every CPU
// can take. See dense_kernel_impl.inc.

#include "nn/dense_kernel.hpp"

namespace sindyrl::nn::kernel_baseline {

constexpr long kLanes = 4;
constexpr int kRows = 3;
constexpr int kPanels = 4;

#include "nn/dense_kernel_impl.inc"

}  // namespace sindyrl::nn::kernel_baseline
