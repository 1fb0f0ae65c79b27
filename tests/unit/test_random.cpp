// Rng: the stream is defined by random.hpp alone (values below from
// tests/reference/sindyrl_rng.py, its Python transcription).

#include <catch2/catch.hpp>
#include <cmath>

#include "core/random.hpp"

namespace sindyrl {
namespace {

TEST_CASE("rng: known values of the defined stream", "[random]") {
  Rng a(42);
  CHECK(a.NextU64() == 0x15780b2e0c2ec716ULL);
  CHECK(a.NextU64() == 0x6104d9866d113a7eULL);
  CHECK(a.NextU64() == 0xae17533239e499a1ULL);
  Rng b(0);
  CHECK(b.NextU64() == 0x99ec5f36cb75f2b4ULL);
  CHECK(b.NextU64() == 0xbf6e1f784956452aULL);
  Rng c(7);
  CHECK(c.Uniform() == 0.7005764821796896);
  CHECK(c.Uniform() == 0.2787512294737843);
  CHECK(c.Normal() == Approx(0.5870995807125804).epsilon(1e-15));
  CHECK(c.Normal() == Approx(-0.0700574685343677).epsilon(1e-15));
  CHECK(c.Normal() == Approx(0.09447186106493802).epsilon(1e-15));
}

TEST_CASE("rng: same seed, same stream, and Seed restarts it", "[random]") {
  Rng a(123), b(123), c(124);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const uint64_t va = a.NextU64();
    CHECK(va == b.NextU64());
    differs = differs || va != c.NextU64();
  }
  CHECK(differs);
  Rng d(5);
  const double n1 = d.Normal();  // leaves a spare normal behind
  d.Seed(5);
  CHECK(d.Normal() == n1);  // the spare is dropped on reseeding
}

TEST_CASE("rng: uniform range and moments", "[random]") {
  Rng rng(99);
  constexpr int n = 200000;
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    sum += u;
    sum2 += u * u;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  CHECK(mean == Approx(0.5).margin(0.005));
  CHECK(var == Approx(1.0 / 12.0).margin(0.002));
  for (int i = 0; i < 1000; ++i) {
    const double u = rng.Uniform(-4.0, 2.0);
    REQUIRE(u >= -4.0);
    REQUIRE(u < 2.0);
  }
}

TEST_CASE("rng: normal moments", "[random]") {
  Rng rng(2);
  constexpr int n = 200000;
  double sum = 0.0, sum2 = 0.0, sum4 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double z = rng.Normal();
    REQUIRE(std::isfinite(z));
    sum += z;
    sum2 += z * z;
    sum4 += z * z * z * z;
  }
  CHECK(sum / n == Approx(0.0).margin(0.01));
  CHECK(sum2 / n == Approx(1.0).margin(0.015));
  CHECK(sum4 / n == Approx(3.0).margin(0.1));  // kurtosis of a normal
  double s = 0.0;
  for (int i = 0; i < 20000; ++i) s += rng.Normal(5.0, 0.1);
  CHECK(s / 20000 == Approx(5.0).margin(0.005));
}

}  // namespace
}  // namespace sindyrl
