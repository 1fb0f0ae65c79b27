// FormatEquation(s): PySINDy's equations(precision) / print() text. Expected strings are
// pysindy_reference.format_equation's output for the same coefficients.

#include <catch2/catch.hpp>

#include "optimizer/stlsq.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;

std::string Eq(std::vector<double> c, int precision = 3) {
  static const Names kNames{"a", "b", "c", "d"};
  Eigen::RowVectorXd row(static_cast<Eigen::Index>(c.size()));
  for (size_t i = 0; i < c.size(); ++i) row(static_cast<Eigen::Index>(i)) = c[i];
  return FormatEquation(row, Names(kNames.begin(), kNames.begin() + c.size()), precision);
}

TEST_CASE("equations: sign slot, join, empty row", "[equations]") {
  CHECK(Eq({1.0, -2.0, 0.0, 3.14159}) == " 1.000 a + -2.000 b +  3.142 d");
  CHECK(Eq({-9.81, -0.1, 1.0}) == "-9.810 a + -0.100 b +  1.000 c");
  CHECK(Eq({0.0, 0.0, 0.0, 0.0}) == " 0.000");
  CHECK(Eq({1234.5678}) == " 1234.568 a");
  CHECK(Eq({1e-20}) == " 0.000");
}

TEST_CASE("equations: a term is dropped when rint(c * 10^p) is 0 (half to even)", "[equations]") {
  // 0.0005 * 1000 is 0.5, which rounds to even (0): dropped. Round-half-away would keep it.
  CHECK(Eq({0.0005}) == " 0.000");
  CHECK(Eq({-0.0005}) == " 0.000");
  CHECK(Eq({0.0004999999}) == " 0.000");
  // 1.5 rounds to 2: kept, and printed from the exact binary value.
  CHECK(Eq({0.0015}) == " 0.002 a");
  CHECK(Eq({-0.0015}) == "-0.002 a");
  CHECK(Eq({0.0025}) == " 0.003 a");
  CHECK(Eq({-0.0006}) == "-0.001 a");
  CHECK(Eq({2.0005}) == " 2.001 a");
  CHECK(Eq({0.0005, 0.0015}) == " 0.002 b");
}

TEST_CASE("equations: the precision argument", "[equations]") {
  CHECK(Eq({0.0, 0.0}, 2) == " 0.00");
  CHECK(Eq({0.005}, 2) == " 0.00");    // 0.5 → 0: dropped
  CHECK(Eq({0.015}, 2) == " 0.01 a");  // 1.5 → 2: kept; 0.015 is 0.01499… in binary
  CHECK(Eq({0.0105}, 2) == " 0.01 a");
  CHECK(Eq({0.25}, 1) == " 0.2 a");
  CHECK(Eq({0.35}, 1) == " 0.3 a");
  CHECK(Eq({-1.23456, 7.0}, 4) == "-1.2346 a +  7.0000 b");
}

TEST_CASE("equations: print lines, one per target", "[equations]") {
  Eigen::MatrixXd coef(3, 2);
  coef << 1.0, 0.0,  //
      0.0, 0.0,      //
      -0.25, 0.125;
  CHECK(FormatEquations(coef, {"x", "y"}, {"p", "v", "w"}) ==
        Names{"(p)' =  1.000 x", "(v)' =  0.000", "(w)' = -0.250 x +  0.125 y"});
  CHECK(FormatEquations(coef, {"x", "y"}, {"p", "v", "w"}, 1) ==
        Names{"(p)' =  1.0 x", "(v)' =  0.0", "(w)' = -0.2 x +  0.1 y"});
}

}  // namespace
}  // namespace sindyrl
