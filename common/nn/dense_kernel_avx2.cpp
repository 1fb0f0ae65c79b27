// The dense layer kernel with AVX2 (8 floats per vector, 16 registers). Built with -mavx2 only
// where CMake adds it (x86-64); called only on CPUs that have AVX2. See dense_kernel_impl.inc.

#if defined(__AVX2__)

#include "nn/dense_kernel.hpp"

namespace sindyrl::nn::kernel_avx2 {

constexpr long kLanes = 8;
constexpr int kRows = 3;
constexpr int kPanels = 4;

#include "nn/dense_kernel_impl.inc"

}  // namespace sindyrl::nn::kernel_avx2

#endif
