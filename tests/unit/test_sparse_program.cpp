// SparseProgram: the fused kernel's form of a Ξ over its library.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "model/sparse_program.hpp"

namespace sindyrl {
namespace {

LibraryOptions Degree(int d) {
  LibraryOptions lib;
  lib.polynomial_degree = d;
  return lib;
}

int Column(const FeatureLibrary& lib, const std::string& name) {
  const std::vector<std::string> n = lib.names();
  const auto it = std::find(n.begin(), n.end(), name);
  REQUIRE(it != n.end());
  return static_cast<int>(it - n.begin());
}

TEST_CASE("sparse program: only the terms Ξ uses, prefixes once, the library's bits",
          "[model][kernel]") {
  LibraryOptions lib = Degree(3);
  lib.terms = {"sin(a) * b", "cos(a)", "sin(a)"};
  const FeatureLibrary library(lib, {"a", "b", "u"});
  Eigen::MatrixXd coef = Eigen::MatrixXd::Zero(2, library.size());
  coef(0, Column(library, "a b")) = 1.0;
  coef(0, Column(library, "a b^2")) = 2.0;  // shares the prefix a·b
  coef(1, Column(library, "a b")) = 3.0;
  coef(1, Column(library, "1")) = 0.5;
  coef(1, Column(library, "sin(a) b")) = 4.0;
  coef(1, Column(library, "cos(a)")) = 5.0;
  coef(1, Column(library, "b")) = 6.0;
  const SparseProgram p = CompileSparseProgram(library, coef, 2, 1);
  // a·b, a·b·b, sin(a)·b, and one sincos for sin(a), cos(a).
  CHECK(p.ops.size() == 4);
  CHECK(std::count_if(p.ops.begin(), p.ops.end(),
                      [](const SparseOp& o) { return o.kind == SparseOp::kSinCos; }) == 1);
  CHECK(p.slots == 3 + 5);
  REQUIRE(p.outputs.size() == 2);
  CHECK(p.outputs[0].count == 2);
  CHECK(p.outputs[0].bias == 0.0);
  CHECK(p.outputs[1].count == 4);
  CHECK(p.outputs[1].bias == 0.5);
  // Evaluating the program by hand gives the library's columns, bit for bit for the products.
  Rng rng(2);
  Eigen::MatrixXd z(50, 3), theta;
  for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = rng.Normal(0.0, 2.0);
  library.Evaluate(z, &theta);
  for (Eigen::Index r = 0; r < z.rows(); ++r) {
    std::vector<double> s(static_cast<size_t>(p.slots));
    for (int v = 0; v < 3; ++v) s[static_cast<size_t>(v)] = z(r, v);
    for (const SparseOp& o : p.ops) {
      const double a = s[static_cast<size_t>(o.a)];
      if (o.kind == SparseOp::kMul) s[static_cast<size_t>(o.dst)] = a * s[static_cast<size_t>(o.b)];
      if (o.kind == SparseOp::kSinCos) {
        s[static_cast<size_t>(o.dst)] = std::sin(a);
        s[static_cast<size_t>(o.b)] = std::cos(a);
      }
    }
    for (const SparseNonzero& nz : p.nonzeros)
      CHECK(s[static_cast<size_t>(nz.slot)] == theta(r, nz.term));
  }
  // The union over members: every pair nonzero in one of them.
  Eigen::MatrixXd other = Eigen::MatrixXd::Zero(2, library.size());
  other(0, Column(library, "u^3")) = 1.0;
  const SparseProgram u = CompileUnionProgram(library, {coef, other}, 2, 1);
  CHECK(u.outputs[0].count == 3);
  CHECK(u.outputs[1].bias_term == Column(library, "1"));
}

}  // namespace
}  // namespace sindyrl
