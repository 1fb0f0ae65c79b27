// FeatureLibrary: PySINDy's PolynomialLibrary order and names, explicit terms, evaluation.

#include <catch2/catch.hpp>
#include <cmath>
#include <sstream>

#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using test::InvalidMessage;
using Names = std::vector<std::string>;

// Value of a PySINDy-style polynomial name ("x^2 y", "1") at z, read from the name itself.
double ValueFromName(const std::string& name, const Names& vars, const Eigen::VectorXd& z) {
  if (name == "1") return 1.0;
  double value = 1.0;
  std::istringstream in(name);
  std::string factor;
  while (in >> factor) {
    const auto caret = factor.find('^');
    const std::string var = factor.substr(0, caret);
    const int power = caret == std::string::npos ? 1 : std::stoi(factor.substr(caret + 1));
    const auto it = std::find(vars.begin(), vars.end(), var);
    REQUIRE(it != vars.end());
    value *= std::pow(z(it - vars.begin()), power);
  }
  return value;
}

LibraryOptions Polynomial(int degree, bool include_bias = true) {
  LibraryOptions options;
  options.polynomial_degree = degree;
  options.include_bias = include_bias;
  return options;
}

LibraryOptions Explicit(Names terms) {
  LibraryOptions options;
  options.terms = std::move(terms);
  return options;
}

TEST_CASE("polynomial library: PySINDy's order and names", "[library]") {
  const auto fixture = test::LoadFixture("library_names.json");
  REQUIRE(fixture["libraries"].size() >= 8);
  for (const auto& lib : fixture["libraries"]) {
    const Names inputs = lib["inputs"].get<Names>();
    const Names expected = lib["names"].get<Names>();
    CAPTURE(lib["inputs"].dump(), lib["degree"].get<int>(), lib["include_bias"].get<bool>());
    FeatureLibrary library(Polynomial(lib["degree"], lib["include_bias"]), inputs);
    CHECK(library.names() == expected);
    CHECK(library.size() == static_cast<int>(expected.size()));
    CHECK(library.num_variables() == static_cast<int>(inputs.size()));
    CHECK(library.variable_names() == inputs);
  }
}

TEST_CASE("polynomial library: sizes and the documented default", "[library]") {
  // C(n + d, d) monomials up to degree d over n variables.
  CHECK(FeatureLibrary(Polynomial(2), {"a", "b", "c", "d"}).size() == 15);
  CHECK(FeatureLibrary(Polynomial(3), {"a", "b", "c", "d"}).size() == 35);
  CHECK(FeatureLibrary(Polynomial(3, false), {"a", "b", "c", "d"}).size() == 34);
  CHECK(FeatureLibrary(Polynomial(1), {"x"}).names() == Names{"1", "x"});
  // Neither a degree nor terms: degree 2.
  CHECK(FeatureLibrary(LibraryOptions{}, {"x", "u"}).names() ==
        Names{"1", "x", "u", "x^2", "x u", "u^2"});
}

TEST_CASE("polynomial library: evaluation matches the names", "[library]") {
  const Names vars{"x", "y", "z"};
  FeatureLibrary library(Polynomial(3), vars);
  const Names names = library.names();
  Rng rng(7);
  Eigen::MatrixXd z(6, 3);
  for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = rng.Uniform(-2.0, 2.0);
  Eigen::MatrixXd theta;
  library.Evaluate(z, &theta);
  REQUIRE(theta.rows() == 6);
  REQUIRE(theta.cols() == library.size());
  for (Eigen::Index i = 0; i < z.rows(); ++i) {
    const Eigen::VectorXd point = library.EvaluatePoint(z.row(i).transpose());
    REQUIRE(point.size() == library.size());
    for (int j = 0; j < library.size(); ++j) {
      CAPTURE(i, names[j]);
      const double expected = ValueFromName(names[j], vars, z.row(i).transpose());
      CHECK(theta(i, j) == Approx(expected).epsilon(1e-14).margin(1e-14));
      CHECK(point(j) == theta(i, j));
    }
  }
}

TEST_CASE("library: the (x, u) block form equals the concatenated form", "[library]") {
  LibraryOptions options = Polynomial(2);
  options.terms = {"sin(th)", "cos(th) * u"};
  FeatureLibrary library(options, {"th", "w", "u"});
  Rng rng(3);
  Eigen::MatrixXd x(5, 2), u(5, 1);
  for (Eigen::Index i = 0; i < x.size(); ++i) x(i) = rng.Uniform(-3.0, 3.0);
  for (Eigen::Index i = 0; i < u.size(); ++i) u(i) = rng.Uniform(-3.0, 3.0);
  Eigen::MatrixXd z(5, 3);
  z << x, u;
  Eigen::MatrixXd a, b;
  library.Evaluate(z, &a);
  library.Evaluate(x, u, &b);
  CHECK(a == b);
  // Resized whatever its previous shape.
  Eigen::MatrixXd c = Eigen::MatrixXd::Constant(1, 1, 42.0);
  library.Evaluate(x, u, &c);
  CHECK(c == a);
}

TEST_CASE("explicit terms: values and PySINDy-style names", "[library]") {
  const Names vars{"x", "y"};
  FeatureLibrary library(
      Explicit({"1", "x", "x^2", "x*y", "sin(x)", "cos(x)", " x * y^3 ", "sin( y )", "cos(y)*x"}),
      vars);
  CHECK(library.names() ==
        Names{"1", "x", "x^2", "x y", "sin(x)", "cos(x)", "x y^3", "sin(y)", "cos(y) x"});
  const double x = 0.7, y = -1.3;
  Eigen::VectorXd z(2);
  z << x, y;
  const Eigen::VectorXd v = library.EvaluatePoint(z);
  REQUIRE(v.size() == 9);
  CHECK(v(0) == 1.0);
  CHECK(v(1) == Approx(x));
  CHECK(v(2) == Approx(x * x));
  CHECK(v(3) == Approx(x * y));
  CHECK(v(4) == Approx(std::sin(x)));
  CHECK(v(5) == Approx(std::cos(x)));
  CHECK(v(6) == Approx(x * y * y * y));
  CHECK(v(7) == Approx(std::sin(y)));
  CHECK(v(8) == Approx(std::cos(y) * x));
}

TEST_CASE("explicit terms follow the polynomial ones", "[library]") {
  LibraryOptions options = Polynomial(1);
  options.terms = {"sin(th)", "th^2 * u"};
  FeatureLibrary library(options, {"th", "u"});
  CHECK(library.names() == Names{"1", "th", "u", "sin(th)", "th^2 u"});
}

TEST_CASE("ParseTerm: factors and name", "[library]") {
  const Names vars{"x", "y", "u"};
  const Term t = ParseTerm("x^2 * u", vars, "f");
  REQUIRE(t.factors.size() == 2);
  CHECK(t.factors[0] == Factor{Factor::Kind::kPower, 0, 2});
  CHECK(t.factors[1] == Factor{Factor::Kind::kPower, 2, 1});
  CHECK(t.name == "x^2 u");
  const Term s = ParseTerm("cos(y)", vars, "f");
  REQUIRE(s.factors.size() == 1);
  CHECK(s.factors[0].kind == Factor::Kind::kCos);
  CHECK(s.factors[0].var == 1);
  CHECK(ParseTerm(" 1 ", vars, "f").factors.empty());
}

TEST_CASE("bad terms: invalid_argument naming the field and the position", "[library]") {
  const Names vars{"x", "y"};
  struct Bad {
    std::string term;
    int position;  // 0-based character of the error; the message may count from 0 or 1
  };
  // Each sits at index 1 of the list, after a good term.
  const std::vector<Bad> bad = {
      {"x*w", 2},      // unknown name
      {"x^a", 2},      // bad power
      {"x^", 2},       // missing power
      {"x^1.5", 2},    // non-integer power
      {"x*", 2},       // empty factor at the end
      {"x**y", 2},     // empty factor in the middle
      {"sin(", -1},    // unclosed
      {"sin()", -1},   // nothing inside
      {"tan(x)", -1},  // unknown function
      {"", -1},        // empty term
  };
  for (const auto& b : bad) {
    CAPTURE(b.term);
    const std::string message = InvalidMessage([&] {
      FeatureLibrary(Explicit({"y", b.term}), vars);
    });
    CAPTURE(message);
    CHECK(message.find("terms[1]") != std::string::npos);
    if (!b.term.empty()) CHECK(message.find("position") != std::string::npos);
    if (b.position >= 0) {
      const bool names_position =
          message.find("position " + std::to_string(b.position)) != std::string::npos ||
          message.find("position " + std::to_string(b.position + 1)) != std::string::npos;
      CHECK(names_position);
    }
  }
  // ParseTerm reports the field it is given.
  CHECK(InvalidMessage([&] { ParseTerm("z", vars, "my.field"); }).find("my.field") !=
        std::string::npos);
}

TEST_CASE("duplicate terms are refused", "[library]") {
  const Names vars{"x", "y"};
  // Same canonical product written twice.
  std::string m = InvalidMessage([&] { FeatureLibrary(Explicit({"x*y", "y * x"}), vars); });
  CAPTURE(m);
  CHECK(m.find("terms[1]") != std::string::npos);
  // An explicit term that the polynomial part already has.
  LibraryOptions options = Polynomial(2);
  options.terms = {"sin(x)", "x^2"};
  m = InvalidMessage([&] { FeatureLibrary(options, vars); });
  CAPTURE(m);
  CHECK(m.find("terms[1]") != std::string::npos);
  options.terms = {"1"};
  CHECK_FALSE(InvalidMessage([&] { FeatureLibrary(options, vars); }).empty());
  options.terms = {"sin(x)", "sin( x )"};
  CHECK_FALSE(InvalidMessage([&] { FeatureLibrary(options, vars); }).empty());
}

TEST_CASE("LibraryOptions::Validate names the field", "[library]") {
  CHECK_FALSE(Polynomial(2).Validate());
  CHECK_FALSE(Explicit({"x"}).Validate());
  REQUIRE(Polynomial(-1).Validate());
  CHECK(Polynomial(-1).Validate()->field == "polynomial_degree");
  CHECK(InvalidMessage([] { FeatureLibrary(Polynomial(-1), {"x"}); }).find("polynomial_degree") !=
        std::string::npos);
}

}  // namespace
}  // namespace sindyrl
