// Philox4x32-10 against Random123's published answers, the planner's stream layout, and the
// kernels' vectorised draws against the scalar definition on every instruction-set path.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "core/philox.hpp"
#include "nn/kernel_isa.hpp"
#include "planner/rollout_internal.hpp"

namespace sindyrl {
namespace {

constexpr nn::KernelIsa kAllIsas[] = {nn::KernelIsa::kBaseline, nn::KernelIsa::kAvx2,
                                      nn::KernelIsa::kAvx512};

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
  CHECK(WordToOpenUnitF(0) == 0x1p-24f);
  CHECK(WordToOpenUnitF(0xffffffffu) == 1.0f - 0x1p-24f);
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

ControlProblem Bounds(std::vector<double> lo, std::vector<double> hi) {
  ControlProblem p;
  p.u_low = Eigen::Map<Eigen::VectorXd>(lo.data(), static_cast<Eigen::Index>(lo.size()));
  p.u_high = Eigen::Map<Eigen::VectorXd>(hi.data(), static_cast<Eigen::Index>(hi.size()));
  return p;
}

TEST_CASE("philox: the kernels' uniform draws are the scalar definition, bit for bit",
          "[random][philox][kernel]") {
  const ControlProblem p = Bounds({-4.0, 0.0, -1e-3}, {4.0, 3.0, 2e-3});
  const DrawStream s{9, 4, 0, DrawPurpose::kUniformAction};
  for (int rows : {1, 3, 8, 17, 300, 1001}) {
    for (int nu : {1, 3}) {
      for (int h : {1, 2, 5, 30}) {
        ActionTape tape;
        tape.Resize(rows, h, nu);
        const ControlProblem q = nu == 1 ? Bounds({-4.0}, {4.0}) : p;
        for (nn::KernelIsa isa : kAllIsas) {
          if (!nn::KernelIsaAvailable(isa)) continue;
          CAPTURE(rows, nu, h, nn::KernelIsaName(isa));
          DrawUniform(s, q, &tape, isa, 1);
          int wrong = 0;
          for (int r = 0; r < rows; ++r) {
            for (int k = 0; k < h; ++k) {
              for (int j = 0; j < nu; ++j) {
                const uint32_t w =
                    s.Word(static_cast<uint32_t>(r), static_cast<uint32_t>(k * nu + j));
                const double want = q.u_low(j) + (q.u_high(j) - q.u_low(j)) * WordToOpenUnit(w);
                if (std::memcmp(&want, &tape.at(r, k, j), sizeof want) != 0) ++wrong;
              }
            }
          }
          CHECK(wrong == 0);
        }
      }
    }
  }
}

TEST_CASE("philox: the kernels' normal draws are Box-Muller (in float) of the words",
          "[random][philox][kernel]") {
  const ControlProblem p = Bounds({-4.0, -1.0}, {4.0, 1.0});
  const DrawStream s{3, 11, 2, DrawPurpose::kNormalAction};
  const int rows = 531, h = 7, nu = 2;
  Eigen::MatrixXd mean(h, nu), sd(h, nu);
  for (int k = 0; k < h; ++k) {
    mean.row(k) << 0.1 * k, -0.05 * k;
    sd.row(k) << 1.5, 0.2 + 0.01 * k;
  }
  for (nn::KernelIsa isa : kAllIsas) {
    if (!nn::KernelIsaAvailable(isa)) continue;
    CAPTURE(nn::KernelIsaName(isa));
    ActionTape tape;
    tape.Resize(rows, h, nu);
    DrawNormal(s, mean, sd, p, &tape, isa, 1);
    double worst = 0.0;
    for (int r = 0; r < rows; ++r) {
      for (int d = 0; d < h * nu; ++d) {
        const int k = d / nu, j = d % nu;
        // Draws 4g + 2i and 4g + 2i + 1 share the words (4g + 2i, 4g + 2i + 1).
        const uint32_t pair = static_cast<uint32_t>(d & ~1);
        const double u1 = WordToOpenUnitF(s.Word(static_cast<uint32_t>(r), pair));
        const double u2 = WordToOpenUnitF(s.Word(static_cast<uint32_t>(r), pair + 1));
        const double radius = std::sqrt(-2.0 * std::log(u1));
        const double z =
            d % 2 == 0 ? radius * std::cos(2 * M_PI * u2) : radius * std::sin(2 * M_PI * u2);
        const double want =
            r == 0 ? mean(k, j) : std::clamp(mean(k, j) + sd(k, j) * z, p.u_low(j), p.u_high(j));
        worst = std::max(worst, std::abs(tape.at(r, k, j) - want) / std::max(1.0, sd(k, j)));
      }
    }
    CHECK(worst < 4e-6);  // float Box-Muller (|z| < 5.8, a few float ulps) against double
  }
}

TEST_CASE("philox: draws do not depend on the thread count or the row chunks", "[random][philox]") {
  const ControlProblem p = Bounds({-2.0}, {2.0});
  const DrawStream s{5, 1, 0, DrawPurpose::kUniformAction};
  Eigen::MatrixXd mean = Eigen::MatrixXd::Zero(30, 1), sd = Eigen::MatrixXd::Ones(30, 1);
  for (nn::KernelIsa isa : kAllIsas) {
    if (!nn::KernelIsaAvailable(isa)) continue;
    CAPTURE(nn::KernelIsaName(isa));
    ActionTape one, two;
    one.Resize(5000, 30, 1);
    two.Resize(5000, 30, 1);
    DrawUniform(s, p, &one, isa, 1);
    DrawUniform(s, p, &two, isa, 2);
    CHECK(one.Sequence(4999) == two.Sequence(4999));
    bool same = true;
    for (int r = 0; r < 5000; ++r) same = same && one.Sequence(r) == two.Sequence(r);
    CHECK(same);
    DrawNormal(s, mean, sd, p, &one, isa, 1);
    DrawNormal(s, mean, sd, p, &two, isa, 2);
    same = true;
    for (int r = 0; r < 5000; ++r) same = same && one.Sequence(r) == two.Sequence(r);
    CHECK(same);
  }
}

}  // namespace
}  // namespace sindyrl
