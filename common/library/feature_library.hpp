#pragma once
// The candidate-term library Θ(z) over the variables z = (state, action).
//
// Polynomial terms follow PySINDy's PolynomialLibrary exactly: bias "1" first (unless
// include_bias is false), then degree 1, 2, ..., d, and within a degree the combinations with
// replacement of the variable indices in index order (states, then actions). Names join the
// factors with spaces, powers as "x^2": "1", "x", "u", "x^2", "x u", ...
//
// Explicit terms follow the polynomial ones. Grammar:
//   term   := "1" | factor ("*" factor)*
//   factor := NAME ["^" INT] | "sin(" NAME ")" | "cos(" NAME ")"
// with optional spaces around tokens. Their response name is PySINDy-style: factors separated
// by one space ("sin_th thdot", "x^2 u", "sin(th)"). Duplicate terms (same canonical product,
// polynomial or explicit) are refused.

#include <Eigen/Dense>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/angle_pair.hpp"
#include "core/error.hpp"

namespace sindyrl {

// What a library does with cos² + sin² = 1 on a declared angle pair (c, s): kReduce leaves
// out every monomial m·s^k (k ≥ 2) whose two neighbours m·s^(k−2) and m·c²·s^(k−2) are in the
// library (on the circle it is their difference, so Ξ would not be unique: the constant,
// c² and s² terms could take any values that add up); kKeep keeps the full library.
enum class AngleIdentities { kKeep, kReduce };
const char* AngleIdentitiesName(AngleIdentities a);  // "keep", "reduce"
std::optional<AngleIdentities> ParseAngleIdentities(std::string_view name);

struct LibraryOptions {
  // All monomials up to this degree; nullopt: no polynomial part. When neither a degree nor
  // terms are given, degree() is kDefaultDegree.
  std::optional<int> polynomial_degree;
  bool include_bias = true;
  std::vector<std::string> terms;
  // Nothing: kReduce when the session declares angle pairs (kKeep does not matter without).
  std::optional<AngleIdentities> angle_identities;

  static constexpr int kDefaultDegree = 2;
  static constexpr int kMaxDegree = 6;
  static constexpr int kMaxPower = 10;

  // The first field that is wrong ("polynomial_degree"), or nothing.
  Issue Validate() const;
  // The polynomial degree used: the given one, kDefaultDegree when neither a degree nor terms
  // are given, else none.
  std::optional<int> degree() const;
  // Features the library will have over `variables` inputs (a double, so a huge library is
  // refused before it is built): C(n + d, d)-style counts of the polynomial part plus the
  // explicit terms (exact for a valid library, whose terms never duplicate each other).
  double CountFeatures(int variables) const;
};

// One factor of a term: variable `var` raised to `power`, or sin/cos of it.
struct Factor {
  enum class Kind { kPower, kSin, kCos };
  Kind kind = Kind::kPower;
  int var = 0;
  int power = 1;
  bool operator==(const Factor&) const = default;
};

// A product of factors; empty = the constant 1.
struct Term {
  std::vector<Factor> factors;
  std::string name;
};

class FeatureLibrary {
 public:
  FeatureLibrary() = default;
  // variable_names: state names then action names; angles: pairs of variable indices the
  // identities apply to. Throws FieldError naming "terms[i]" with the character position and
  // reason for a bad term (or "" when there are no terms).
  FeatureLibrary(const LibraryOptions& options, std::vector<std::string> variable_names,
                 const std::vector<AnglePair>& angles = {});

  int size() const { return static_cast<int>(terms_.size()); }
  int num_variables() const { return static_cast<int>(variable_names_.size()); }
  const std::vector<Term>& terms() const { return terms_; }
  std::vector<std::string> names() const;
  // The names with other variable names in the factors (PySINDy's discrete print lines name
  // x[k] where the features name x).
  std::vector<std::string> names(const std::vector<std::string>& variable_names) const;
  const std::vector<std::string>& variable_names() const { return variable_names_; }
  // The terms the angle identities left out, in library order.
  const std::vector<std::string>& dropped() const { return dropped_; }

  // z: n × num_variables (one sample per row). theta: resized to n × size().
  void Evaluate(const Eigen::MatrixXd& z, Eigen::MatrixXd* theta) const;
  // Same for z given as its two blocks x (n × nx) and u (n × nu), without concatenating.
  void Evaluate(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, Eigen::MatrixXd* theta) const;
  // One point (size num_variables) → size() values.
  Eigen::VectorXd EvaluatePoint(const Eigen::VectorXd& z) const;
  // ∂Θ_j/∂z_v at one point: size() × num_variables(), exact (the product rule over a term's
  // factors, with products of the other factors rather than quotients, so zeros are exact).
  Eigen::MatrixXd Jacobian(const Eigen::VectorXd& z) const;

 private:
  std::vector<std::string> variable_names_;
  std::vector<Term> terms_;
  std::vector<std::string> dropped_;
};

// Parses one explicit term. Throws FieldError {field, "('text') at position P: reason"}.
Term ParseTerm(const std::string& text, const std::vector<std::string>& variable_names,
               const std::string& field);

}  // namespace sindyrl
