// The fused rollout kernel for baseline x86-64 (SSE2, 2 doubles per vector, no FMA: a·b + c is
// a multiply and an add) with SLEEF's sse2 functions: the path every CPU can take, and the one
// the others are tested against. Elsewhere (not x86-64) the same 2-lane code calls SLEEF's
// scalar functions lane by lane. See rollout_kernel_impl.inc.

#include <sleef.h>

#include <cstdint>

#include "planner/rollout_kernel.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace sindyrl::rollout::kernel_baseline {
namespace {

constexpr int kLanes = 2;
typedef double Vec __attribute__((vector_size(16)));
typedef uint64_t U64 __attribute__((vector_size(16)));
typedef int64_t I64 __attribute__((vector_size(16)));
typedef float F32 __attribute__((vector_size(16)));  // the normals' float lanes: 2·kLanes

inline Vec Fma(Vec a, Vec b, Vec c) { return a * b + c; }
inline Vec Splat(double v) { return Vec{v, v}; }
inline bool AllSet(I64 m) { return (m[0] & m[1]) != 0; }

#if defined(__SSE2__)
// √ is a single correctly rounded instruction (what Sleef_sqrtd2_u05 computes), inlined.
inline Vec Sqrt(Vec x) { return _mm_sqrt_pd(x); }
inline Vec Hypot(Vec x, Vec y) { return Sleef_hypotd2_u05sse2(x, y); }
inline Vec Atan2(Vec y, Vec x) { return Sleef_atan2d2_u35sse2(y, x); }
inline Vec Sin(Vec x) { return Sleef_sind2_u10sse2(x); }
inline Vec Cos(Vec x) { return Sleef_cosd2_u10sse2(x); }
inline void SinCos(Vec x, Vec* s, Vec* c) {
  const Sleef___m128d_2 r = Sleef_sincosd2_u10sse2(x);
  *s = r.x;
  *c = r.y;
}
inline Vec Rint(Vec x) { return Sleef_rintd2_sse2(x); }
inline F32 LogF(F32 x) { return Sleef_logf4_u35sse2(x); }
inline F32 SqrtF(F32 x) { return _mm_sqrt_ps(x); }
inline void SinCosPiF(F32 x, F32* s, F32* c) {
  const Sleef___m128_2 r = Sleef_sincospif4_u35sse2(x);
  *s = r.x;
  *c = r.y;
}
inline U64 MulWide(U64 a, U64 b) { return (U64)_mm_mul_epu32((__m128i)a, (__m128i)b); }
#else
inline Vec Sqrt(Vec x) { return Vec{Sleef_sqrt_u05(x[0]), Sleef_sqrt_u05(x[1])}; }
inline Vec Hypot(Vec x, Vec y) {
  return Vec{Sleef_hypot_u05(x[0], y[0]), Sleef_hypot_u05(x[1], y[1])};
}
inline Vec Atan2(Vec y, Vec x) {
  return Vec{Sleef_atan2_u35(y[0], x[0]), Sleef_atan2_u35(y[1], x[1])};
}
inline Vec Sin(Vec x) { return Vec{Sleef_sin_u10(x[0]), Sleef_sin_u10(x[1])}; }
inline Vec Cos(Vec x) { return Vec{Sleef_cos_u10(x[0]), Sleef_cos_u10(x[1])}; }
inline void SinCos(Vec x, Vec* s, Vec* c) {
  *s = Sin(x);
  *c = Cos(x);
}
inline Vec Rint(Vec x) { return Vec{Sleef_rint(x[0]), Sleef_rint(x[1])}; }
inline F32 LogF(F32 x) {
  return F32{Sleef_logf_u35(x[0]), Sleef_logf_u35(x[1]), Sleef_logf_u35(x[2]),
             Sleef_logf_u35(x[3])};
}
inline F32 SqrtF(F32 x) {
  return F32{Sleef_sqrtf_u05(x[0]), Sleef_sqrtf_u05(x[1]), Sleef_sqrtf_u05(x[2]),
             Sleef_sqrtf_u05(x[3])};
}
inline void SinCosPiF(F32 x, F32* s, F32* c) {
  for (int l = 0; l < 4; ++l) {
    const Sleef_float2 r = Sleef_sincospif_u35(x[l]);
    (*s)[l] = r.x;
    (*c)[l] = r.y;
  }
}
inline U64 MulWide(U64 a, U64 b) {
  const U64 low = U64{} + 0xffffffffu;
  return (a & low) * (b & low);
}
#endif

}  // namespace

#include "planner/rollout_kernel_impl.inc"

}  // namespace sindyrl::rollout::kernel_baseline
