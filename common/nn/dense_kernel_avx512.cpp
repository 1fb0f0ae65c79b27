// The dense layer kernel with AVX-512F (16 floats per vector, 32 registers). Built with
// -mavx512f only where CMake adds it (x86-64); called only on CPUs that have AVX-512F. See
// dense_kernel_impl.inc.

#if defined(__AVX512F__)

#include "nn/dense_kernel.hpp"

namespace sindyrl::nn::kernel_avx512 {

constexpr long kLanes = 16;
constexpr int kRows = 6;
constexpr int kPanels = 4;

#include "nn/dense_kernel_impl.inc"

}  // namespace sindyrl::nn::kernel_avx512

#endif
