// Philox4x32-10 against Random123's published answers, and the planner's stream layout.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "core/philox.hpp"

namespace sindyrl {
namespace {

TEST_CASE("philox: Random123's known answers (kat_vectors, philox4x32 10)", "[random][philox]") {
  // counter, key → output, as in Random123's tests/kat_vectors.
  CHECK(Philox4x32({0, 0, 0, 0}, {0, 0}) ==
        PhiloxCounter{0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8});
  CHECK(Philox4x32({0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff}, {0xffffffff, 0xffffffff}) ==
        PhiloxCounter{0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd});
  CHECK(Philox4x32({0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344}, {0xa4093822, 0x299f31d0}) ==
        PhiloxCounter{0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1});
  static_assert(Philox4x32({0, 0, 0, 0}, {0, 0})[0] == 0x6627e8d5, "constexpr");
}

TEST_CASE("philox: the stream layout", "[random][philox]") {
  const DrawStream s{0x0123456789abcdefULL, 7, 3, DrawPurpose::kNormalAction};
  CHECK(s.Key() == PhiloxKey{0x89abcdef, 0x01234567});
  CHECK(s.Word3() == (3u | 2u << 16));
  // Draw d of row r is word d mod 4 of group ⌊d / 4⌋.
  for (uint32_t d : {0u, 1u, 3u, 4u, 9u, 119u}) {
    CAPTURE(d);
    CHECK(s.Word(5, d) == Philox4x32({5, d / 4, 7, s.Word3()}, s.Key())[d % 4]);
  }
  // Every coordinate changes the word.
  const uint32_t w = s.Word(5, 9);
  CHECK(DrawStream{s.seed + 1, 7, 3, s.purpose}.Word(5, 9) != w);
  CHECK(DrawStream{s.seed, 8, 3, s.purpose}.Word(5, 9) != w);
  CHECK(DrawStream{s.seed, 7, 4, s.purpose}.Word(5, 9) != w);
  CHECK(DrawStream{s.seed, 7, 3, DrawPurpose::kMember}.Word(5, 9) != w);
  CHECK(s.Word(6, 9) != w);
  CHECK(s.Word(5, 10) != w);
}

TEST_CASE("philox: words as uniforms and members", "[random][philox]") {
  CHECK(WordToOpenUnit(0) == 0x1p-33);
  CHECK(WordToOpenUnit(0xffffffffu) == 1.0 - 0x1p-33);
  CHECK(WordToOpenUnit(0x80000000u) == 0.5 + 0x1p-33);
  CHECK(WordToMember(0, 20) == 0);
  CHECK(WordToMember(0xffffffffu, 20) == 19);
  CHECK(WordToMember(0x80000000u, 20) == 10);
  // Moments of many words.
  const DrawStream s{42, 0, 0, DrawPurpose::kUniformAction};
  double sum = 0, sum2 = 0;
  int counts[20] = {};
  constexpr int n = 100000;
  for (int i = 0; i < n; ++i) {
    const uint32_t w = s.Word(static_cast<uint32_t>(i / 4), static_cast<uint32_t>(i % 4));
    const double u = WordToOpenUnit(w);
    sum += u;
    sum2 += u * u;
    ++counts[WordToMember(w, 20)];
  }
  CHECK(sum / n == Approx(0.5).margin(0.005));
  CHECK(sum2 / n - (sum / n) * (sum / n) == Approx(1.0 / 12).margin(0.002));
  for (int c : counts) CHECK(c == Approx(n / 20).margin(n / 20 * 0.1));
}

}  // namespace
}  // namespace sindyrl
