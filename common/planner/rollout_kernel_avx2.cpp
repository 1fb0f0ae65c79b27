// The fused rollout kernel with AVX2 and FMA (4 doubles per vector) and SLEEF's avx2 functions.
// Built with -mavx2 -mfma only where CMake adds them (x86-64); called only on CPUs that have
// both. See rollout_kernel_impl.inc.

#if defined(__AVX2__) && defined(__FMA__)

#include <immintrin.h>
#include <sleef.h>

#include <cstdint>

#include "planner/rollout_kernel.hpp"

namespace sindyrl::rollout::kernel_avx2 {
namespace {

constexpr int kLanes = 4;
typedef double Vec __attribute__((vector_size(32)));
typedef uint64_t U64 __attribute__((vector_size(32)));
typedef int64_t I64 __attribute__((vector_size(32)));
typedef float F32 __attribute__((vector_size(32)));  // the normals' float lanes: 2·kLanes

inline Vec Fma(Vec a, Vec b, Vec c) { return _mm256_fmadd_pd(a, b, c); }
inline Vec Splat(double v) { return _mm256_set1_pd(v); }
inline bool AllSet(I64 m) { return _mm256_movemask_pd((__m256d)m) == 0xf; }
// √ and rint are single correctly rounded instructions (what Sleef_sqrtd4_u05 and Sleef_rintd4
// compute), inlined rather than called.
inline Vec Sqrt(Vec x) { return _mm256_sqrt_pd(x); }
inline Vec Hypot(Vec x, Vec y) { return Sleef_hypotd4_u05avx2(x, y); }
inline Vec Atan2(Vec y, Vec x) { return Sleef_atan2d4_u35avx2(y, x); }
inline Vec Sin(Vec x) { return Sleef_sind4_u10avx2(x); }
inline Vec Cos(Vec x) { return Sleef_cosd4_u10avx2(x); }
inline void SinCos(Vec x, Vec* s, Vec* c) {
  const Sleef___m256d_2 r = Sleef_sincosd4_u10avx2(x);
  *s = r.x;
  *c = r.y;
}
inline Vec Rint(Vec x) { return _mm256_round_pd(x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }
inline F32 LogF(F32 x) { return Sleef_logf8_u35avx2(x); }
inline F32 SqrtF(F32 x) { return _mm256_sqrt_ps(x); }
inline void SinCosPiF(F32 x, F32* s, F32* c) {
  const Sleef___m256_2 r = Sleef_sincospif8_u35avx2(x);
  *s = r.x;
  *c = r.y;
}
inline U64 MulWide(U64 a, U64 b) { return (U64)_mm256_mul_epu32((__m256i)a, (__m256i)b); }

}  // namespace

#include "planner/rollout_kernel_impl.inc"

}  // namespace sindyrl::rollout::kernel_avx2

#endif
