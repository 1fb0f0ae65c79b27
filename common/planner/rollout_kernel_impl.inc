// The fused rollout kernel and the planners' draws, included by rollout_kernel_{baseline,avx2,
// avx512}.cpp inside their own namespace after defining
//   kLanes                 doubles per vector (2, 4 or 8; the file's flags make them native),
//   Vec, U64, I64          vectors of kLanes double, uint64_t, int64_t,
//   Fma(a, b, c)           a·b + c (one rounding where the ISA has FMA),
//   Splat(x), AllSet(m)    a vector of x; whether every lane of a comparison is true,
//   Sqrt, Hypot, Atan2(y, x), Sin, Cos, SinCos(x, &s, &c), Rint
//                          SLEEF's functions at the accuracies of rollout_kernel.hpp,
//   F32, LogF, SqrtF, SinCosPiF   2·kLanes floats and the normals' float functions,
//   MulWide(a, b)          the 64-bit products of the low 32 bits of each lane.
// Everything here has internal linkage but the IsaKernels table, and the file includes no
// header with inline functions, so no differently compiled copy of an inline function can leak
// into the rest of the program. Only lane-wise operations: a row's bits do not depend on its
// neighbours.

namespace {

constexpr int kVecs = 8;               // vectors per slot: the register block
constexpr int kRows = kLanes * kVecs;  // rows per register block
static_assert(kBlockRows % kRows == 0, "a work block is whole register blocks");

constexpr double kTwoPiHi = 6.283185307179586;       // 2π rounded to double
constexpr double kTwoPiLo = 2.4492935982947064e-16;  // 2π − kTwoPiHi
constexpr double kInvTwoPi = 0.15915494309189535;
constexpr double kPi = 3.141592653589793;
constexpr double kInf = __builtin_inf();
// c² + s² in [2⁻¹⁰⁰⁰, 2¹⁰⁰⁰]: √ of it is accurate and nothing overflowed; outside, hypot.
constexpr double kTiny = 0x1p-1000, kHuge = 0x1p1000;

inline U64 SplatU(uint64_t v) { return U64{} + v; }

inline Vec Load(const double* p) {
  Vec v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
inline void Store(double* p, Vec v) { __builtin_memcpy(p, &v, sizeof v); }

// ---- Philox4x32-10 in lanes: each 64-bit lane holds one 32-bit word (core/philox.hpp) -------

struct Words {
  U64 w[4];
};

// The key schedule, splatted once per call rather than once per round.
struct KeySchedule {
  U64 k0[10], k1[10];
  KeySchedule(uint32_t a, uint32_t b) {
    for (int round = 0; round < 10; ++round) {
      k0[round] = SplatU(a);
      k1[round] = SplatU(b);
      a += 0x9E3779B9u;
      b += 0xBB67AE85u;
    }
  }
};

inline Words Philox(U64 c0, U64 c1, U64 c2, U64 c3, const KeySchedule& key) {
  const U64 m0 = SplatU(0xD2511F53u), m1 = SplatU(0xCD9E8D57u), low = SplatU(0xffffffffu);
#pragma GCC unroll 10
  for (int round = 0; round < 10; ++round) {
    const U64 p0 = MulWide(m0, c0), p1 = MulWide(m1, c2);
    const U64 n0 = (p1 >> 32) ^ c1 ^ key.k0[round];
    const U64 n2 = (p0 >> 32) ^ c3 ^ key.k1[round];
    c0 = n0;
    c1 = p1 & low;
    c2 = n2;
    c3 = p0 & low;
  }
  return {{c0, c1, c2, c3}};
}

// Counter rows row0 … row0 + kLanes − 1, group g.
template <int L>
inline U64 LaneIndex() {
  U64 v = {};
  for (int l = 0; l < L; ++l) v[l] = static_cast<uint64_t>(l);
  return v;
}

inline Words PhiloxRows(uint64_t row0, uint32_t group, uint32_t plan, uint32_t word3,
                        const KeySchedule& key) {
  static const U64 kLane = LaneIndex<kLanes>();
  const U64 rows = (SplatU(row0) + kLane) & SplatU(0xffffffffu);  // the row mod 2³²
  return Philox(rows, SplatU(group), SplatU(plan), SplatU(word3), key);
}

// (w + ½)·2⁻³² exactly: the word under 2⁵²'s exponent is 2⁵² + w.
inline Vec OpenUnit(U64 w) {
  const Vec big = (Vec)(w | SplatU(0x4330000000000000ull));
  return (big - Splat(0x1p52 - 0.5)) * Splat(0x1p-32);
}

typedef uint32_t U32h __attribute__((vector_size(4 * kLanes)));
typedef int32_t I32h __attribute__((vector_size(4 * kLanes)));
typedef float F32h __attribute__((vector_size(4 * kLanes)));

// [a, b] and the halves of a float vector, as shuffles (no round trip through memory).
template <int L, typename H>
inline auto Cat(H a, H b) {
  if constexpr (L == 8) {
    return __builtin_shufflevector(a, b, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  } else if constexpr (L == 4) {
    return __builtin_shufflevector(a, b, 0, 1, 2, 3, 4, 5, 6, 7);
  } else {
    return __builtin_shufflevector(a, b, 0, 1, 2, 3);
  }
}
template <int L, typename F>
inline auto HalfOf(F f, int h) {
  if constexpr (L == 8) {
    return h == 0 ? __builtin_shufflevector(f, f, 0, 1, 2, 3, 4, 5, 6, 7)
                  : __builtin_shufflevector(f, f, 8, 9, 10, 11, 12, 13, 14, 15);
  } else if constexpr (L == 4) {
    return h == 0 ? __builtin_shufflevector(f, f, 0, 1, 2, 3)
                  : __builtin_shufflevector(f, f, 4, 5, 6, 7);
  } else {
    return h == 0 ? __builtin_shufflevector(f, f, 0, 1) : __builtin_shufflevector(f, f, 2, 3);
  }
}

// Words a (lanes 0 … kLanes−1) and b (the rest) as float uniforms ((w >> 9) + ½)·2⁻²³ in (0, 1),
// exact in float.
inline F32 OpenUnitF(U64 a, U64 b) {
  const F32h fa = __builtin_convertvector((I32h) __builtin_convertvector(a >> 9, U32h), F32h);
  const F32h fb = __builtin_convertvector((I32h) __builtin_convertvector(b >> 9, U32h), F32h);
  const F32 f = Cat<kLanes>(fa, fb);
  return (f + 0.5f) * 0x1p-23f;
}

inline Vec Half(F32 f, int h) {
  const F32h x = HalfOf<kLanes>(f, h);
  return __builtin_convertvector(x, Vec);
}

// ---- draws: the four draws of a group of rows' words ---------------------------------------

struct GroupConstants {
  int count;  // draws in this group (4, or fewer in the last)
  Vec lo[4], hi[4], span[4], mean[4], stddev[4];
};

inline void SetupGroup(const DrawArgs& d, bool normal, int g, GroupConstants* c) {
  c->count = d.draws - 4 * g < 4 ? d.draws - 4 * g : 4;
  for (int q = 0; q < c->count; ++q) {
    const int draw = 4 * g + q, j = draw % d.nu;
    c->lo[q] = Splat(d.lo[j]);
    if (normal) {
      c->hi[q] = Splat(d.hi[j]);
      c->mean[q] = Splat(d.mean[draw]);
      c->stddev[q] = Splat(d.stddev[draw]);
    } else {
      c->span[q] = Splat(d.span[j]);
    }
  }
}

inline void UniformFromWords(const GroupConstants& c, const Words& w, Vec* v) {
  for (int q = 0; q < 4; ++q) {
    if (q < c.count) v[q] = c.lo[q] + c.span[q] * OpenUnit(w.w[q]);
  }
}

// Box-Muller in float, both pairs of a group in one vector: (w0, w1) → draws 0 and 1 (cos,
// sin), (w2, w3) → draws 2 and 3. Inputs: u1 = OpenUnitF(w0, w2), u2 = 2·OpenUnitF(w1, w3).
inline void NormalInputs(const Words& w, F32* u1, F32* u2) {
  *u1 = OpenUnitF(w.w[0], w.w[2]);
  *u2 = 2.0f * OpenUnitF(w.w[1], w.w[3]);
}
inline void NormalFromParts(const GroupConstants& c, F32 radius, F32 s, F32 cs, Vec* v) {
  const F32 zc = radius * cs, zs = radius * s;
  const Vec z[4] = {Half(zc, 0), Half(zs, 0), Half(zc, 1), Half(zs, 1)};
  for (int q = 0; q < 4; ++q) {
    if (q >= c.count) break;
    Vec x = c.mean[q] + c.stddev[q] * z[q];
    x = x < c.lo[q] ? c.lo[q] : x;
    v[q] = x > c.hi[q] ? c.hi[q] : x;
  }
}
inline void NormalFromWords(const GroupConstants& c, const Words& w, Vec* v) {
  F32 u1, u2, s, cs;
  NormalInputs(w, &u1, &u2);
  const F32 radius = SqrtF(-2.0f * LogF(u1));
  SinCosPiF(u2, &s, &cs);
  NormalFromParts(c, radius, s, cs, v);
}

// ---- the block -----------------------------------------------------------------------------

struct Block {
  const KernelArgs& a;
  Vec* s;    // slot q's vector v at s[q·kVecs + v]
  int rows;  // valid rows of this register block
  int64_t candidate, out_row, draw_row;
  int member;  // ≥ 0, or −1 drawn
  int64_t lane_member[kRows];
  const KeySchedule* draw_key;  // fused draws: their key, and the group drawn last
  int cached_group;
  Vec cache[4][kVecs];

  Vec* S(int q) const { return s + q * kVecs; }
};

// Fused draws: group g of this block's rows, into the cache and the tape (valid rows).
inline void DrawGroup(Block& b, int g) {
  const DrawArgs& d = *b.a.draw;
  GroupConstants c;
  SetupGroup(d, b.a.draw_normal, g, &c);
  double* out = d.out + 4 * g * d.ld + b.candidate;
  for (int v = 0; v < kVecs; ++v) {
    const Words w = PhiloxRows(static_cast<uint64_t>(b.candidate + v * kLanes),
                               static_cast<uint32_t>(g), d.plan, d.word3, *b.draw_key);
    Vec x[4];
    if (b.a.draw_normal) {
      NormalFromWords(c, w, x);
    } else {
      UniformFromWords(c, w, x);
    }
    for (int q = 0; q < c.count; ++q) b.cache[q][v] = x[q];
  }
  if (d.mean_row0 && b.candidate == 0) {
    for (int q = 0; q < c.count; ++q) b.cache[q][0][0] = d.mean[4 * g + q];
  }
  for (int q = 0; q < c.count; ++q) {
    double* row = out + q * d.ld;
    if (b.rows == kRows) {
      for (int v = 0; v < kVecs; ++v) Store(row + v * kLanes, b.cache[q][v]);
    } else {
      const double* x = reinterpret_cast<const double*>(b.cache[q]);
      for (int r = 0; r < b.rows; ++r) row[r] = x[r];
    }
  }
}

inline void LoadActions(Block& b, int k) {
  const KernelArgs& a = b.a;
  if (a.draw) {
    for (int j = 0; j < a.nu; ++j) {
      const int d = k * a.nu + j;
      if (d / 4 != b.cached_group) {
        b.cached_group = d / 4;
        DrawGroup(b, d / 4);
      }
      Vec* u = b.S(a.nx + j);
      for (int v = 0; v < kVecs; ++v) u[v] = b.cache[d % 4][v];
    }
    return;
  }
  for (int j = 0; j < a.nu; ++j) {
    const double* p = a.actions[k] + j * a.ld + b.candidate;
    Vec* u = b.S(a.nx + j);
    if (b.rows == kRows) {
      for (int v = 0; v < kVecs; ++v) u[v] = Load(p + v * kLanes);
    } else {
      double* d = reinterpret_cast<double*>(u);
      for (int r = 0; r < kRows; ++r) d[r] = p[r < b.rows ? r : b.rows - 1];
    }
  }
}

inline void DrawMembers(Block& b, int k) {
  const KernelArgs& a = b.a;
  const KeySchedule key(a.draw_key[0], a.draw_key[1]);
  for (int v = 0; v < kVecs; ++v) {
    const Words w = PhiloxRows(static_cast<uint64_t>(b.draw_row + v * kLanes),
                               static_cast<uint32_t>(k) / 4, a.draw_plan, a.draw_word3, key);
    const U64 word = w.w[k % 4];
    for (int l = 0; l < kLanes; ++l) {
      b.lane_member[v * kLanes + l] =
          static_cast<int64_t>((word[l] * static_cast<uint64_t>(a.members)) >> 32);
    }
  }
}

// Member-per-lane coefficient table[m·stride + index].
inline void Gathered(const Block& b, int64_t index, Vec* out) {
  double* d = reinterpret_cast<double*>(out);
  for (int r = 0; r < kRows; ++r) d[r] = b.a.table[b.lane_member[r] * b.a.table_stride + index];
}

// M·ẇ = r in every lane: r in the velocity states' slots from f, M's entries row-major from
// mass_base. Cramer's rule needs no pivoting: the fit's guard keeps det M at least 1e-3 of its
// largest over the angle torus (mechanics/mass_matrix_fit.hpp).
inline void Solve(Block& b, int f) {
  const KernelArgs& a = b.a;
  const int nv = a.nv;
  auto m = [&](int i, int j, int v) { return b.S(a.mass_base + i * nv + j)[v]; };
  Vec* r[kKernelMaxVelocities] = {};
  for (int i = 0; i < nv; ++i) r[i] = b.S(f + a.velocities[i]);
  for (int v = 0; v < kVecs; ++v) {
    if (nv == 1) {
      r[0][v] = r[0][v] / m(0, 0, v);
    } else if (nv == 2) {
      const Vec det = m(0, 0, v) * m(1, 1, v) - m(0, 1, v) * m(1, 0, v);
      const Vec r0 = r[0][v], r1 = r[1][v];
      r[0][v] = (r0 * m(1, 1, v) - m(0, 1, v) * r1) / det;
      r[1][v] = (m(0, 0, v) * r1 - m(1, 0, v) * r0) / det;
    } else {
      // The cofactors cᵢⱼ; ẇ = adj(M)·r / det, adj(M)ᵢⱼ = cⱼᵢ.
      const Vec m00 = m(0, 0, v), m01 = m(0, 1, v), m02 = m(0, 2, v);
      const Vec m10 = m(1, 0, v), m11 = m(1, 1, v), m12 = m(1, 2, v);
      const Vec m20 = m(2, 0, v), m21 = m(2, 1, v), m22 = m(2, 2, v);
      const Vec c00 = m11 * m22 - m12 * m21, c01 = m12 * m20 - m10 * m22,
                c02 = m10 * m21 - m11 * m20;
      const Vec c10 = m02 * m21 - m01 * m22, c11 = m00 * m22 - m02 * m20,
                c12 = m01 * m20 - m00 * m21;
      const Vec c20 = m01 * m12 - m02 * m11, c21 = m02 * m10 - m00 * m12,
                c22 = m00 * m11 - m01 * m10;
      const Vec det = m00 * c00 + m01 * c01 + m02 * c02;
      const Vec r0 = r[0][v], r1 = r[1][v], r2 = r[2][v];
      r[0][v] = (c00 * r0 + c10 * r1 + c20 * r2) / det;
      r[1][v] = (c01 * r0 + c11 * r1 + c21 * r2) / det;
      r[2][v] = (c02 * r0 + c12 * r1 + c22 * r2) / det;
    }
  }
}

// f(slots 0 … nx+nu−1) into slots f … f+nx−1.
inline void EvalModel(Block& b, int f) {
  const KernelArgs& a = b.a;
  const bool drawn = b.member < 0;
  const KernelProgram& p = drawn ? a.gather : a.programs[b.member];
  for (int o = 0; o < p.num_ops; ++o) {
    const SparseOp op = p.ops[o];
    Vec* dst = b.S(op.dst);
    const Vec* x = b.S(op.a);
    switch (op.kind) {
      case SparseOp::kMul: {
        const Vec* y = b.S(op.b);
        for (int v = 0; v < kVecs; ++v) dst[v] = x[v] * y[v];
        break;
      }
      case SparseOp::kSin:
        for (int v = 0; v < kVecs; ++v) dst[v] = Sin(x[v]);
        break;
      case SparseOp::kCos:
        for (int v = 0; v < kVecs; ++v) dst[v] = Cos(x[v]);
        break;
      case SparseOp::kSinCos: {
        Vec* c = b.S(op.b);
        for (int v = 0; v < kVecs; ++v) SinCos(x[v], &dst[v], &c[v]);
        break;
      }
    }
  }
  const int outputs = a.nx + a.nv * a.nv;
  for (int i = 0; i < outputs; ++i) {
    const SparseOutput& out = p.outputs[i];
    Vec acc[kVecs];
    if (!drawn) {
      for (int v = 0; v < kVecs; ++v) acc[v] = Splat(out.bias);
      for (int z = out.begin; z < out.begin + out.count; ++z) {
        const Vec c = Splat(p.nonzeros[z].coef);
        const Vec* x = b.S(p.nonzeros[z].slot);
        for (int v = 0; v < kVecs; ++v) acc[v] = Fma(c, x[v], acc[v]);
      }
    } else {
      const int64_t row = static_cast<int64_t>(i) * a.features;
      if (out.bias_term >= 0) {
        Gathered(b, row + out.bias_term, acc);
      } else {
        for (int v = 0; v < kVecs; ++v) acc[v] = Splat(0.0);
      }
      for (int z = out.begin; z < out.begin + out.count; ++z) {
        Vec c[kVecs];
        Gathered(b, row + p.nonzeros[z].term, c);
        const Vec* x = b.S(p.nonzeros[z].slot);
        for (int v = 0; v < kVecs; ++v) acc[v] = Fma(c[v], x[v], acc[v]);
      }
    }
    Vec* dst = b.S(i < a.nx ? f + i : a.mass_base + (i - a.nx));
    for (int v = 0; v < kVecs; ++v) dst[v] = acc[v];
  }
  if (a.nv > 0) Solve(b, f);
}

// x ← base + h·k for every state (x in slots 0 … nx−1).
inline void Stage(Block& b, int base, int k, double h) {
  const Vec hv = Splat(h);
  for (int i = 0; i < b.a.nx; ++i) {
    const Vec* x0 = b.S(base + i);
    const Vec* d = b.S(k + i);
    Vec* x = b.S(i);
    for (int v = 0; v < kVecs; ++v) x[v] = Fma(hv, d[v], x0[v]);
  }
}

inline void ModelStep(Block& b, int k) {
  const KernelArgs& a = b.a;
  const int nx = a.nx, f = a.slot_base;
  if (b.member < 0) DrawMembers(b, k);
  switch (a.step) {
    case Step::kEuler: {
      EvalModel(b, f);
      const Vec dt = Splat(a.dt);
      for (int i = 0; i < nx; ++i) {
        Vec* x = b.S(i);
        const Vec* d = b.S(f + i);
        for (int v = 0; v < kVecs; ++v) x[v] = Fma(dt, d[v], x[v]);
      }
      break;
    }
    case Step::kDiscrete:
      EvalModel(b, f);
      for (int i = 0; i < nx; ++i) {
        Vec* x = b.S(i);
        const Vec* d = b.S(f + i);
        for (int v = 0; v < kVecs; ++v) x[v] = d[v];
      }
      break;
    case Step::kRk4: {
      // Slots: f: k1, then saved x, k2, k3, k4 (nx each).
      const int saved = f + nx, k2 = f + 2 * nx, k3 = f + 3 * nx, k4 = f + 4 * nx;
      for (int i = 0; i < nx; ++i) {
        const Vec* x = b.S(i);
        Vec* c = b.S(saved + i);
        for (int v = 0; v < kVecs; ++v) c[v] = x[v];
      }
      EvalModel(b, f);
      Stage(b, saved, f, 0.5 * a.dt);
      EvalModel(b, k2);
      Stage(b, saved, k2, 0.5 * a.dt);
      EvalModel(b, k3);
      Stage(b, saved, k3, a.dt);
      EvalModel(b, k4);
      const Vec two = Splat(2.0), h6 = Splat(a.dt / 6.0);
      for (int i = 0; i < nx; ++i) {
        Vec* x = b.S(i);
        const Vec *x0 = b.S(saved + i), *d1 = b.S(f + i), *d2 = b.S(k2 + i), *d3 = b.S(k3 + i),
                  *d4 = b.S(k4 + i);
        for (int v = 0; v < kVecs; ++v) {
          const Vec sum = Fma(two, d3[v], Fma(two, d2[v], d1[v])) + d4[v];
          x[v] = Fma(h6, sum, x0[v]);
        }
      }
      break;
    }
  }
  for (int p = 0; p < a.num_angles; ++p) {
    Vec* c = b.S(a.angles[2 * p]);
    Vec* s = b.S(a.angles[2 * p + 1]);
    for (int v = 0; v < kVecs; ++v) {
      const Vec r2 = Fma(c[v], c[v], s[v] * s[v]);
      Vec r = Sqrt(r2);
      const I64 ok = (r2 >= Splat(kTiny)) & (r2 <= Splat(kHuge));
      if (!AllSet(ok)) r = ok ? r : Hypot(c[v], s[v]);
      // A state at the origin has no angle; leave it (the cost reads atan2(0, 0) = 0).
      const I64 positive = r > Splat(0.0);
      const Vec inv = Splat(1.0) / r;
      c[v] = positive ? c[v] * inv : c[v];
      s[v] = positive ? s[v] * inv : s[v];
    }
  }
}

inline void Score(Block& b, int k) {
  const KernelArgs& a = b.a;
  Vec* cost = b.S(a.slots - 2);
  for (int t = 0; t < a.num_cost; ++t) {
    const KernelCost& c = a.cost[t];
    const Vec w = Splat(c.weight);
    const Vec* x = b.S(c.a);
    switch (c.kind) {
      case KernelCost::kState:
      case KernelCost::kReference: {
        const Vec target =
            Splat(c.kind == KernelCost::kState ? c.target : a.references[c.b * a.horizon + k]);
        for (int v = 0; v < kVecs; ++v) {
          const Vec d = x[v] - target;
          cost[v] = Fma(w, d * d, cost[v]);
        }
        break;
      }
      case KernelCost::kAngle: {
        const Vec* y = b.S(c.b);
        const Vec target = Splat(c.target);
        for (int v = 0; v < kVecs; ++v) {
          const Vec e = Atan2(y[v], x[v]) - target;
          // e − 2π·rint(e / 2π) in (−π, π], 2π in two parts so the reduction adds no error
          // beyond e's own for |e| ≪ 2⁵⁰.
          const Vec n = Rint(e * Splat(kInvTwoPi));
          Vec r = Fma(-n, Splat(kTwoPiHi), e);
          r = Fma(-n, Splat(kTwoPiLo), r);
          r = r <= Splat(-kPi) ? r + Splat(kTwoPiHi) : r;
          r = r > Splat(kPi) ? r - Splat(kTwoPiHi) : r;
          cost[v] = Fma(w, r * r, cost[v]);
        }
        break;
      }
      case KernelCost::kAction:
        for (int v = 0; v < kVecs; ++v) cost[v] = Fma(w, x[v] * x[v], cost[v]);
        break;
    }
  }
}

// Non-finite states make the check NaN (inf·0, NaN·0); finite ones add nothing.
inline void Check(Block& b) {
  const KernelArgs& a = b.a;
  Vec* check = b.S(a.slots - 1);
  const Vec zero = Splat(0.0);
  for (int i = 0; i < a.nx; ++i) {
    const Vec* x = b.S(i);
    for (int v = 0; v < kVecs; ++v) check[v] = Fma(x[v], zero, check[v]);
  }
}

inline void RecordStates(Block& b, int s) {
  const KernelArgs& a = b.a;
  const int64_t steps = a.horizon + (a.last_step ? 0 : -1);
  for (int r = 0; r < b.rows; ++r) {
    double* out = a.states + ((b.out_row + r) * (steps + 1) + s) * a.nx;
    for (int i = 0; i < a.nx; ++i) out[i] = reinterpret_cast<const double*>(b.S(i))[r];
  }
}

void RunRegisterBlock(Block& b) {
  const KernelArgs& a = b.a;
  for (int i = 0; i < a.nx; ++i) {
    Vec* x = b.S(i);
    for (int v = 0; v < kVecs; ++v) x[v] = Splat(a.x0[i]);
  }
  Vec* cost = b.S(a.slots - 2);
  Vec* check = b.S(a.slots - 1);
  for (int v = 0; v < kVecs; ++v) cost[v] = check[v] = Splat(0.0);
  if (a.states) RecordStates(b, 0);
  // A continuous step keeps a non-finite state non-finite (x + h·(...) with x ±inf or NaN; the
  // projection of a non-finite pair is NaN or leaves it), so checking the last state checks them
  // all; a discrete map may forget one, so its states are checked at every step.
  const bool every_step = a.step == Step::kDiscrete;
  for (int k = 0; k < a.horizon; ++k) {
    LoadActions(b, k);
    if (a.score) {
      Score(b, k);
      if (every_step) Check(b);
    }
    // The state after the last action is not scored; only a terminal cost reads it.
    if (k + 1 == a.horizon && !a.last_step && !a.terminal) break;
    ModelStep(b, k);
    if (a.states && (a.last_step || k + 1 < a.horizon)) RecordStates(b, k + 1);
  }
  if (a.terminal) {
    for (int i = 0; i < a.nx; ++i) {
      const double* x = reinterpret_cast<const double*>(b.S(i));
      for (int r = 0; r < b.rows; ++r) a.terminal[i * a.terminal_ld + b.out_row + r] = x[r];
    }
  }
  if (!a.costs) return;
  if (!every_step) Check(b);
  double total[kRows];
  for (int v = 0; v < kVecs; ++v) {
    const Vec c = cost[v] + check[v];
    Store(total + v * kLanes, c - c == Splat(0.0) ? c : Splat(kInf));
  }
  for (int r = 0; r < b.rows; ++r) a.costs[b.out_row + r] = total[r];
}

void Run(const KernelArgs& a, const KernelBlock* blocks, int count, double* scratch) {
  const KeySchedule key = a.draw ? KeySchedule(a.draw->key[0], a.draw->key[1]) : KeySchedule(0, 0);
  Block b{a, reinterpret_cast<Vec*>(scratch), 0, 0, 0, 0, 0, {}, &key, -1, {}};
  for (int i = 0; i < count; ++i) {
    const KernelBlock& kb = blocks[i];
    for (int r0 = 0; r0 < kb.rows; r0 += kRows) {
      b.rows = kb.rows - r0 < kRows ? kb.rows - r0 : kRows;
      b.candidate = kb.candidate + r0;
      b.out_row = kb.out_row + r0;
      b.draw_row = kb.draw_row + r0;
      b.member = kb.member;
      b.cached_group = -1;
      RunRegisterBlock(b);
    }
  }
}

// ---- the separate passes (several copies of the candidates read one tape) -----------------

void Uniform(const DrawArgs& d) {
  const KeySchedule key(d.key[0], d.key[1]);
  for (int g = 0; 4 * g < d.draws; ++g) {
    GroupConstants c;
    SetupGroup(d, false, g, &c);
    double* __restrict out = d.out + 4 * g * d.ld;
    for (int64_t r = 0; r < d.rows; r += kLanes) {
      const int64_t row = d.row_begin + r;
      const Words w =
          PhiloxRows(static_cast<uint64_t>(row), static_cast<uint32_t>(g), d.plan, d.word3, key);
      Vec v[4];
      UniformFromWords(c, w, v);
      for (int q = 0; q < c.count; ++q) {
        if (d.rows - r >= kLanes) {
          Store(out + q * d.ld + row, v[q]);
        } else {
          for (int l = 0; l < d.rows - r; ++l) out[q * d.ld + row + l] = v[q][l];
        }
      }
    }
  }
}

// Eight row chunks at a time, so the SLEEF calls (which spill every live vector) run back to
// back; the same arithmetic per lane as NormalFromWords.
void Normal(const DrawArgs& d) {
  constexpr int kChunks = 8;
  const KeySchedule key(d.key[0], d.key[1]);
  for (int g = 0; 4 * g < d.draws; ++g) {
    GroupConstants c;
    SetupGroup(d, true, g, &c);
    double* __restrict out = d.out + 4 * g * d.ld;
    for (int64_t r0 = 0; r0 < d.rows; r0 += kChunks * kLanes) {
      const int64_t left = d.rows - r0;
      const int chunks =
          left >= kChunks * kLanes ? kChunks : static_cast<int>((left + kLanes - 1) / kLanes);
      F32 u1[kChunks], u2[kChunks], radius[kChunks], s[kChunks], cs[kChunks];
      for (int i = 0; i < chunks; ++i) {
        const Words w = PhiloxRows(static_cast<uint64_t>(d.row_begin + r0 + i * kLanes),
                                   static_cast<uint32_t>(g), d.plan, d.word3, key);
        NormalInputs(w, &u1[i], &u2[i]);
      }
      for (int i = 0; i < chunks; ++i) radius[i] = SqrtF(-2.0f * LogF(u1[i]));
      for (int i = 0; i < chunks; ++i) SinCosPiF(u2[i], &s[i], &cs[i]);
      for (int i = 0; i < chunks; ++i) {
        Vec v[4];
        NormalFromParts(c, radius[i], s[i], cs[i], v);
        const int64_t row = d.row_begin + r0 + i * kLanes;
        const int64_t valid = d.rows - (r0 + i * kLanes);
        for (int q = 0; q < c.count; ++q) {
          if (valid >= kLanes) {
            Store(out + q * d.ld + row, v[q]);
          } else {
            for (int l = 0; l < valid; ++l) out[q * d.ld + row + l] = v[q][l];
          }
        }
      }
    }
  }
  if (d.mean_row0 && d.row_begin == 0 && d.rows > 0) {
    for (int draw = 0; draw < d.draws; ++draw) d.out[draw * d.ld] = d.mean[draw];
  }
}

void Math(MathFunction f, const double* x, const double* y, double* out, double* out2, int64_t n) {
  for (int64_t i = 0; i < n; i += kLanes) {
    Vec a = Splat(0.5), b = Splat(0.5);  // harmless padding past n
    for (int l = 0; l < kLanes && i + l < n; ++l) {
      a[l] = x[i + l];
      b[l] = y ? y[i + l] : 0.5;
    }
    Vec r = a, r2 = a;
    F32 fa = {}, fr, fr2;
    for (int l = 0; l < 2 * kLanes; ++l) fa[l] = l < kLanes ? static_cast<float>(a[l]) : 0.5f;
    switch (f) {
      case MathFunction::kAtan2:
        r = Atan2(a, b);
        break;
      case MathFunction::kSin:
        r = Sin(a);
        break;
      case MathFunction::kCos:
        r = Cos(a);
        break;
      case MathFunction::kSinCos:
        SinCos(a, &r, &r2);
        break;
      case MathFunction::kSqrt:
        r = Sqrt(a);
        break;
      case MathFunction::kHypot:
        r = Hypot(a, b);
        break;
      case MathFunction::kRint:
        r = Rint(a);
        break;
      case MathFunction::kLogF:
        r = Half(LogF(fa), 0);
        break;
      case MathFunction::kSinCosPiF:
        SinCosPiF(fa, &fr, &fr2);
        r = Half(fr, 0);
        r2 = Half(fr2, 0);
        break;
    }
    for (int l = 0; l < kLanes && i + l < n; ++l) {
      out[i + l] = r[l];
      if (out2) out2[i + l] = r2[l];
    }
  }
}

}  // namespace

extern const IsaKernels kKernels = {&Run, &Uniform, &Normal, &Math};
