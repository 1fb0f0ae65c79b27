// The dense layer kernel, included by dense_kernel_{baseline,avx2,avx512}.cpp inside their own
// namespace after defining
//   kLanes  floats per main vector (4, 8 or 16; the file's compile flags make it native),
//   kRows   batch rows per register block,
//   kPanels main vectors per register block (kRows × kPanels accumulators).
// Everything here has internal linkage, and the file includes no header with inline functions,
// so no differently compiled copy of an inline function can leak into the rest of the program.
//
// Each output element is acc = 0; acc = acc + x_k·w_k for k = 0 … in−1; t = acc + b; relu: t < 0
// ? 0 : t. Multiply and add stay separate (-ffp-contract=off on these files): every vector width
// and every blocking computes the same bits.

namespace {

typedef float F4 __attribute__((vector_size(16)));
typedef float F8 __attribute__((vector_size(32)));
typedef float F16 __attribute__((vector_size(64)));

template <int L>
struct VecOf;
template <>
struct VecOf<4> {
  typedef F4 type;
};
template <>
struct VecOf<8> {
  typedef F8 type;
};
template <>
struct VecOf<16> {
  typedef F16 type;
};
typedef typename VecOf<kLanes>::type VMain;

template <typename V>
inline V Load(const float* p) {
  V v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}

template <typename V>
inline void Store(float* p, V v) {
  __builtin_memcpy(p, &v, sizeof v);
}

// R rows × P vectors of y starting at x, w + column, b + column, y + column.
template <typename V, int R, int P>
inline __attribute__((always_inline)) void Tile(const DenseArgs& a, const float* x,
                                                const float* w, const float* b, float* y) {
  constexpr long L = sizeof(V) / sizeof(float);
  V acc[R][P];
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 16
    for (int p = 0; p < P; ++p) acc[r][p] = V{};
  }
  const long in = a.in, ldx = a.ldx, ldw = a.out_p;
  for (long k = 0; k < in; ++k) {
    V wv[P];
#pragma GCC unroll 16
    for (int p = 0; p < P; ++p) wv[p] = Load<V>(w + k * ldw + p * L);
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) {
      const float s = x[r * ldx + k];
#pragma GCC unroll 16
      for (int p = 0; p < P; ++p) acc[r][p] = acc[r][p] + wv[p] * s;
    }
  }
  const V zero = {};
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 16
    for (int p = 0; p < P; ++p) {
      V t = acc[r][p] + Load<V>(b + p * L);
      if (a.relu) t = t < zero ? zero : t;  // NaN stays NaN
      Store(y + r * a.ldy + p * L, t);
    }
  }
}

// R rows, every column.
template <int R>
void Block(const DenseArgs& a, long row) {
  const float* x = a.x + row * a.ldx;
  float* y = a.y + row * a.ldy;
  constexpr long kWide = kLanes * kPanels;
  long c = 0;
  for (; c + kWide <= a.out_p; c += kWide) Tile<VMain, R, kPanels>(a, x, a.w + c, a.b + c, y + c);
  const long rest = (a.out_p - c) / kLanes;  // whole main vectors left, < kPanels
  if constexpr (kPanels > 3) {
    if (rest == 3) Tile<VMain, R, 3>(a, x, a.w + c, a.b + c, y + c);
  }
  if constexpr (kPanels > 2) {
    if (rest == 2) Tile<VMain, R, 2>(a, x, a.w + c, a.b + c, y + c);
  }
  if constexpr (kPanels > 1) {
    if (rest == 1) Tile<VMain, R, 1>(a, x, a.w + c, a.b + c, y + c);
  }
  c += rest * kLanes;
  if constexpr (kLanes > 8) {
    if (a.out_p - c >= 8) {
      Tile<F8, R, 1>(a, x, a.w + c, a.b + c, y + c);
      c += 8;
    }
  }
  if constexpr (kLanes > 4) {
    if (a.out_p - c >= 4) Tile<F4, R, 1>(a, x, a.w + c, a.b + c, y + c);
  }
}

static_assert(kPanels >= 1 && kPanels <= 4, "Block handles up to 4 panels");
static_assert(kRows >= 1 && kRows <= 8, "Dense handles up to 8 rows per block");

}  // namespace

void Dense(const DenseArgs& a) {
  long r = 0;
  for (; r + kRows <= a.n; r += kRows) Block<kRows>(a, r);
  switch (a.n - r) {
    case 7:
      if constexpr (kRows > 7) Block<7>(a, r);
      break;
    case 6:
      if constexpr (kRows > 6) Block<6>(a, r);
      break;
    case 5:
      if constexpr (kRows > 5) Block<5>(a, r);
      break;
    case 4:
      if constexpr (kRows > 4) Block<4>(a, r);
      break;
    case 3:
      if constexpr (kRows > 3) Block<3>(a, r);
      break;
    case 2:
      if constexpr (kRows > 2) Block<2>(a, r);
      break;
    case 1:
      if constexpr (kRows > 1) Block<1>(a, r);
      break;
    default:
      break;
  }
}
