// The fused rollout kernel with AVX-512F (8 doubles per vector) and SLEEF's avx512f functions.
// Built with -mavx512f only where CMake adds it (x86-64); called only on CPUs that have it. See
// rollout_kernel_impl.inc.

#if defined(__AVX512F__)

#include <immintrin.h>
#include <sleef.h>

#include <cstdint>

#include "planner/rollout_kernel.hpp"

namespace sindyrl::rollout::kernel_avx512 {
namespace {

constexpr int kLanes = 8;
typedef double Vec __attribute__((vector_size(64)));
typedef uint64_t U64 __attribute__((vector_size(64)));
typedef int64_t I64 __attribute__((vector_size(64)));
typedef float F32 __attribute__((vector_size(64)));  // the normals' float lanes: 2·kLanes

inline Vec Fma(Vec a, Vec b, Vec c) { return _mm512_fmadd_pd(a, b, c); }
inline Vec Splat(double v) { return _mm512_set1_pd(v); }
inline bool AllSet(I64 m) {
  return _mm512_cmpneq_epi64_mask((__m512i)m, _mm512_setzero_si512()) == 0xff;
}
// √ and rint are single correctly rounded instructions (what Sleef_sqrtd8_u05 and Sleef_rintd8
// compute), inlined rather than called.
// (maskz forms throughout: GCC 12 warns on the undefined source of the unmasked intrinsics.)
inline Vec Sqrt(Vec x) { return _mm512_maskz_sqrt_pd(0xff, x); }
inline Vec Hypot(Vec x, Vec y) { return Sleef_hypotd8_u05avx512f(x, y); }
inline Vec Atan2(Vec y, Vec x) { return Sleef_atan2d8_u35avx512f(y, x); }
inline Vec Sin(Vec x) { return Sleef_sind8_u10avx512f(x); }
inline Vec Cos(Vec x) { return Sleef_cosd8_u10avx512f(x); }
inline void SinCos(Vec x, Vec* s, Vec* c) {
  const Sleef___m512d_2 r = Sleef_sincosd8_u10avx512f(x);
  *s = r.x;
  *c = r.y;
}
inline Vec Rint(Vec x) {
  return _mm512_maskz_roundscale_pd(0xff, x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
}
inline F32 LogF(F32 x) { return Sleef_logf16_u35avx512f(x); }
inline F32 SqrtF(F32 x) { return _mm512_maskz_sqrt_ps(0xffff, x); }
inline void SinCosPiF(F32 x, F32* s, F32* c) {
  const Sleef___m512_2 r = Sleef_sincospif16_u35avx512f(x);
  *s = r.x;
  *c = r.y;
}
inline U64 MulWide(U64 a, U64 b) {
  return (U64)_mm512_maskz_mul_epu32(0xff, (__m512i)a, (__m512i)b);
}

}  // namespace

#include "planner/rollout_kernel_impl.inc"

}  // namespace sindyrl::rollout::kernel_avx512

#endif
