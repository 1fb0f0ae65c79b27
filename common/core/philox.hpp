#pragma once
// Philox4x32-10 (Salmon, Moraes, Dror, Shaw: "Parallel random numbers: as easy as 1, 2, 3",
// SC 2011), a counter-based generator: the 4 × 32-bit output is a keyed bijection of a
// 4 × 32-bit counter, so any draw is computed from its coordinates alone (seed, plan, row,
// step, ...) with no state carried from one draw to the next. That is what lets the planner
// draw its sequences in vector lanes and on any number of threads with the same bits. This is
// the scalar reference; the planner's vector kernels (planner/rollout_kernel_impl.inc) compute
// the same words lane by lane, and the tests hold both to Random123's published answers.
//
// The planner's stream layout (docs/design.md, "Random draws"):
//   key     = (seed mod 2^32, seed / 2^32)
//   counter = (row, group, plan mod 2^32, iteration | purpose << 16)
// where draw d of a row (d = step·nu + action for action draws, d = step for member draws) is
// word d mod 4 of counter group ⌊d / 4⌋.

#include <array>
#include <cstdint>

namespace sindyrl {

using PhiloxCounter = std::array<uint32_t, 4>;
using PhiloxKey = std::array<uint32_t, 2>;

inline constexpr uint32_t kPhiloxM0 = 0xD2511F53u, kPhiloxM1 = 0xCD9E8D57u;
inline constexpr uint32_t kPhiloxW0 = 0x9E3779B9u, kPhiloxW1 = 0xBB67AE85u;
inline constexpr int kPhiloxRounds = 10;

constexpr PhiloxCounter Philox4x32(PhiloxCounter c, PhiloxKey k) {
  for (int round = 0; round < kPhiloxRounds; ++round) {
    if (round > 0) {
      k[0] += kPhiloxW0;
      k[1] += kPhiloxW1;
    }
    const uint64_t p0 = uint64_t{kPhiloxM0} * c[0], p1 = uint64_t{kPhiloxM1} * c[2];
    c = {static_cast<uint32_t>(p1 >> 32) ^ c[1] ^ k[0], static_cast<uint32_t>(p1),
         static_cast<uint32_t>(p0 >> 32) ^ c[3] ^ k[1], static_cast<uint32_t>(p0)};
  }
  return c;
}

// What a planner draw is for: the last counter word's high half, so streams never overlap.
enum class DrawPurpose : uint32_t {
  kUniformAction = 1,  // random shooting: actions uniform in the bounds
  kNormalAction = 2,   // CEM: Gaussian actions around the mean
  kMember = 3,         // ts1: the ensemble member of a row at a step
};

// The coordinates a plan's draws share; row and group vary per draw.
struct DrawStream {
  uint64_t seed = 0;
  uint32_t plan = 0;       // the planner's count of plans, from 0
  uint32_t iteration = 0;  // CEM's iteration (< 2^16), 0 otherwise
  DrawPurpose purpose = DrawPurpose::kUniformAction;

  PhiloxKey Key() const { return {static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32)}; }
  uint32_t Word3() const { return (iteration & 0xffffu) | (static_cast<uint32_t>(purpose) << 16); }
  // Word d of a row's draws.
  uint32_t Word(uint32_t row, uint32_t d) const {
    return Philox4x32({row, d / 4, plan, Word3()}, Key())[d % 4];
  }
};

// A 32-bit word as a uniform in (0, 1): (w + ½)·2⁻³², never 0 or 1, exact in double.
constexpr double WordToOpenUnit(uint32_t w) { return (static_cast<double>(w) + 0.5) * 0x1p-32; }

// The normals' float uniform: ((w >> 9) + ½)·2⁻²³ in (0, 1), exact in float (Box-Muller's
// inputs; 23 bits are plenty for sampling noise, and the tails reach 5.8σ).
constexpr float WordToOpenUnitF(uint32_t w) {
  return (static_cast<float>(w >> 9) + 0.5f) * 0x1p-23f;
}

// Member m ∈ [0, members) of word w: ⌊w·members / 2³²⌋ (bias below members / 2³²).
constexpr int WordToMember(uint32_t w, int members) {
  return static_cast<int>((uint64_t{w} * static_cast<uint64_t>(members)) >> 32);
}

}  // namespace sindyrl
