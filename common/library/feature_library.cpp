#include "library/feature_library.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "core/error.hpp"

namespace sindyrl {
namespace {

constexpr int kMaxPower = LibraryOptions::kMaxPower;

std::string Trim(const std::string& s, size_t* offset) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  if (offset) *offset += b;
  return s.substr(b, e - b);
}

int FindVariable(const std::vector<std::string>& names, const std::string& name) {
  auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

[[noreturn]] void TermError(const std::string& field, const std::string& text, size_t pos,
                            const std::string& reason) {
  std::ostringstream os;
  os << "('" << ShownText(text, kShownTerm) << "') at position " << pos << ": " << reason;
  throw FieldError({field, os.str()});
}

// Canonical identity of a term, for duplicate detection: powers per variable plus the
// sorted trigonometric factors.
std::string CanonicalKey(const Term& term) {
  std::map<int, int> powers;
  std::vector<std::pair<int, int>> trig;
  for (const Factor& f : term.factors) {
    if (f.kind == Factor::Kind::kPower) {
      powers[f.var] += f.power;
    } else {
      trig.emplace_back(static_cast<int>(f.kind), f.var);
    }
  }
  std::sort(trig.begin(), trig.end());
  std::ostringstream os;
  for (auto [v, p] : powers) os << 'p' << v << '^' << p << ';';
  for (auto [k, v] : trig) os << 't' << k << ':' << v << ';';
  return os.str();
}

std::string FactorName(const Factor& f, const std::vector<std::string>& names) {
  switch (f.kind) {
    case Factor::Kind::kSin:
      return "sin(" + names[f.var] + ")";
    case Factor::Kind::kCos:
      return "cos(" + names[f.var] + ")";
    case Factor::Kind::kPower:
      break;
  }
  return f.power == 1 ? names[f.var] : names[f.var] + "^" + std::to_string(f.power);
}

std::string TermName(const Term& term, const std::vector<std::string>& names) {
  if (term.factors.empty()) return "1";
  std::string out;
  for (const Factor& f : term.factors) {
    if (!out.empty()) out += ' ';
    out += FactorName(f, names);
  }
  return out;
}

// Appends every combination with replacement of `n` indices taken `degree` at a time, in
// itertools order (lexicographic, non-decreasing).
void Combinations(int n, int degree, std::vector<std::vector<int>>* out) {
  std::vector<int> c(degree, 0);
  if (degree == 0) {
    out->push_back({});
    return;
  }
  while (true) {
    out->push_back(c);
    int i = degree - 1;
    while (i >= 0 && c[i] == n - 1) --i;
    if (i < 0) return;
    ++c[i];
    for (int j = i + 1; j < degree; ++j) c[j] = c[i];
  }
}

// A term's powers by variable when it is a monomial (power factors only), else nothing.
std::optional<std::map<int, int>> Powers(const Term& term) {
  std::map<int, int> powers;
  for (const Factor& f : term.factors) {
    if (f.kind != Factor::Kind::kPower) return std::nullopt;
    powers[f.var] += f.power;
  }
  return powers;
}

// Which terms cos² + sin² = 1 makes redundant (see AngleIdentities), judged against the whole
// library: m·s^k with k ≥ 2 when m·s^(k−2) and m·c²·s^(k−2) are both in it.
std::vector<bool> Redundant(const std::vector<Term>& terms, const std::vector<AnglePair>& angles) {
  std::set<std::map<int, int>> monomials;
  for (const Term& t : terms) {
    if (auto p = Powers(t)) monomials.insert(*p);
  }
  const auto has = [&](std::map<int, int> p) {
    for (auto it = p.begin(); it != p.end();) it = it->second == 0 ? p.erase(it) : std::next(it);
    return monomials.count(p) > 0;
  };
  std::vector<bool> out(terms.size(), false);
  for (size_t i = 0; i < terms.size(); ++i) {
    const auto p = Powers(terms[i]);
    if (!p) continue;
    for (const AnglePair& a : angles) {
      const auto s = p->find(a.sin_index);
      if (s == p->end() || s->second < 2) continue;
      std::map<int, int> lower = *p;
      lower[a.sin_index] -= 2;
      std::map<int, int> with_cos = lower;
      with_cos[a.cos_index] += 2;
      if (has(lower) && has(with_cos)) out[i] = true;
    }
  }
  return out;
}

}  // namespace

const char* AngleIdentitiesName(AngleIdentities a) {
  return a == AngleIdentities::kReduce ? "reduce" : "keep";
}

std::optional<AngleIdentities> ParseAngleIdentities(std::string_view name) {
  if (name == "reduce") return AngleIdentities::kReduce;
  if (name == "keep") return AngleIdentities::kKeep;
  return std::nullopt;
}

Issue LibraryOptions::Validate() const {
  if (polynomial_degree && (*polynomial_degree < 0 || *polynomial_degree > kMaxDegree)) {
    return FieldIssue{"polynomial_degree", IntegerRange(0, kMaxDegree)};
  }
  return std::nullopt;
}

std::optional<int> LibraryOptions::degree() const {
  if (polynomial_degree) return polynomial_degree;
  if (terms.empty()) return kDefaultDegree;
  return std::nullopt;
}

double LibraryOptions::CountFeatures(int variables) const {
  double count = static_cast<double>(terms.size());
  if (const std::optional<int> d = degree()) {
    for (int k = include_bias ? 0 : 1; k <= *d; ++k) {
      double c = 1.0;  // combinations with replacement of `variables` taken k at a time
      for (int i = 1; i <= k; ++i) c = c * (variables + i - 1) / i;
      count += c;
    }
  }
  return count;
}

Term ParseTerm(const std::string& text, const std::vector<std::string>& variable_names,
               const std::string& field) {
  Term term;
  size_t start = 0;
  const std::string whole = Trim(text, &start);
  if (whole.empty()) TermError(field, text, 0, "the term is empty");
  if (whole == "1") {
    term.name.assign(1, '1');  // not = "1": GCC 12 warns falsely (-Wrestrict, its bug 105329)
    return term;
  }
  size_t pos = start;
  std::vector<int> seen;
  while (true) {
    const size_t star = text.find('*', pos);
    const std::string raw =
        text.substr(pos, star == std::string::npos ? std::string::npos : star - pos);
    size_t fpos = pos;
    const std::string f = Trim(raw, &fpos);
    if (f.empty()) TermError(field, text, fpos, "expected a factor");
    Factor factor;
    if (f.rfind("sin(", 0) == 0 || f.rfind("cos(", 0) == 0) {
      factor.kind = f[0] == 's' ? Factor::Kind::kSin : Factor::Kind::kCos;
      if (f.back() != ')') TermError(field, text, fpos + f.size(), "expected ')'");
      size_t npos = fpos + 4;
      const std::string name = Trim(f.substr(4, f.size() - 5), &npos);
      if (name.empty()) TermError(field, text, npos, "expected a variable name inside ()");
      factor.var = FindVariable(variable_names, name);
      if (factor.var < 0)
        TermError(field, text, npos, "unknown variable '" + ShownText(name) + "'");
    } else {
      const size_t caret = f.find('^');
      size_t npos = fpos;
      const std::string name = Trim(f.substr(0, caret), &npos);
      if (name == "1") TermError(field, text, npos, "'1' may only stand alone");
      if (name.empty()) TermError(field, text, npos, "expected a variable name");
      factor.var = FindVariable(variable_names, name);
      if (factor.var < 0) {
        TermError(field, text, npos,
                  "unknown variable '" + ShownText(name) +
                      "' (variables are the state and action names)");
      }
      if (caret != std::string::npos) {
        size_t ppos = fpos + caret + 1;
        const std::string p = Trim(f.substr(caret + 1), &ppos);
        const bool digits = !p.empty() && std::all_of(p.begin(), p.end(), [](char c) {
          return std::isdigit(static_cast<unsigned char>(c));
        });
        if (!digits || p.size() > 2 || std::stoi(p) < 1 || std::stoi(p) > kMaxPower) {
          TermError(field, text, ppos,
                    "the power must be an integer from 1 to " + std::to_string(kMaxPower));
        }
        factor.power = std::stoi(p);
      }
      for (const Factor& g : term.factors) {
        if (g.kind == Factor::Kind::kPower && g.var == factor.var) {
          TermError(field, text, npos,
                    "variable '" + name + "' appears twice; write it once with a power");
        }
      }
    }
    term.factors.push_back(factor);
    if (star == std::string::npos) break;
    pos = star + 1;
  }
  term.name = TermName(term, variable_names);
  return term;
}

FeatureLibrary::FeatureLibrary(const LibraryOptions& options,
                               std::vector<std::string> variable_names,
                               const std::vector<AnglePair>& angles)
    : variable_names_(std::move(variable_names)) {
  if (const Issue issue = options.Validate()) throw FieldError(*issue);
  const int n = num_variables();
  if (const std::optional<int> degree = options.degree()) {
    std::vector<std::vector<int>> combos;
    for (int d = options.include_bias ? 0 : 1; d <= *degree; ++d) Combinations(n, d, &combos);
    for (const auto& combo : combos) {
      Term term;
      for (int v : combo) {
        if (!term.factors.empty() && term.factors.back().var == v) {
          ++term.factors.back().power;
        } else {
          term.factors.push_back(Factor{Factor::Kind::kPower, v, 1});
        }
      }
      term.name = TermName(term, variable_names_);
      terms_.push_back(std::move(term));
    }
  }
  std::map<std::string, size_t> keys;
  for (size_t i = 0; i < terms_.size(); ++i) keys.emplace(CanonicalKey(terms_[i]), i);
  for (size_t i = 0; i < options.terms.size(); ++i) {
    const std::string field = "terms[" + std::to_string(i) + "]";
    Term term = ParseTerm(options.terms[i], variable_names_, field);
    const auto [it, inserted] = keys.emplace(CanonicalKey(term), terms_.size());
    if (!inserted) {
      throw FieldError({field, "('" + ShownText(options.terms[i], kShownTerm) +
                                   "') duplicates the library term '" + terms_[it->second].name +
                                   "'"});
    }
    terms_.push_back(std::move(term));
  }
  if (options.angle_identities.value_or(AngleIdentities::kReduce) == AngleIdentities::kReduce &&
      !angles.empty()) {
    const std::vector<bool> redundant = Redundant(terms_, angles);
    std::vector<Term> kept;
    for (size_t i = 0; i < terms_.size(); ++i) {
      if (redundant[i]) {
        dropped_.push_back(terms_[i].name);
      } else {
        kept.push_back(std::move(terms_[i]));
      }
    }
    terms_ = std::move(kept);
  }
  if (terms_.empty()) throw FieldError({"", "has no terms"});
}

std::vector<std::string> FeatureLibrary::names(const std::vector<std::string>& variables) const {
  std::vector<std::string> out;
  out.reserve(terms_.size());
  for (const Term& t : terms_) out.push_back(TermName(t, variables));
  return out;
}

std::vector<std::string> FeatureLibrary::names() const {
  std::vector<std::string> out;
  out.reserve(terms_.size());
  for (const Term& t : terms_) out.push_back(t.name);
  return out;
}

namespace {

template <typename Column>
void EvaluateInto(const std::vector<Term>& terms, Eigen::Index n, const Column& column,
                  Eigen::MatrixXd* theta) {
  theta->resize(n, static_cast<Eigen::Index>(terms.size()));
  for (size_t j = 0; j < terms.size(); ++j) {
    auto out = theta->col(static_cast<Eigen::Index>(j));
    if (terms[j].factors.empty()) out.setOnes();
    // The first factor is assigned instead of multiplied into ones: 1·x = x exactly, so the
    // bits are the same with one pass fewer per term (the planner evaluates this every step).
    bool first = true;
    const auto multiply = [&](const auto& values) {
      if (first) {
        out = values.matrix();
      } else {
        out.array() *= values;
      }
      first = false;
    };
    for (const Factor& f : terms[j].factors) {
      const auto c = column(f.var);
      switch (f.kind) {
        case Factor::Kind::kPower:
          for (int k = 0; k < f.power; ++k) multiply(c.array());
          break;
        case Factor::Kind::kSin:
          multiply(c.array().sin());
          break;
        case Factor::Kind::kCos:
          multiply(c.array().cos());
          break;
      }
    }
  }
}

}  // namespace

void FeatureLibrary::Evaluate(const Eigen::MatrixXd& z, Eigen::MatrixXd* theta) const {
  if (z.cols() != num_variables()) {
    throw Error(ErrorCode::kInternal, "FeatureLibrary::Evaluate: wrong number of variables");
  }
  EvaluateInto(
      terms_, z.rows(), [&](int v) { return z.col(v); }, theta);
}

void FeatureLibrary::Evaluate(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u,
                              Eigen::MatrixXd* theta) const {
  const int nx = static_cast<int>(x.cols());
  if (nx + u.cols() != num_variables() || (u.cols() > 0 && u.rows() != x.rows())) {
    throw Error(ErrorCode::kInternal, "FeatureLibrary::Evaluate: wrong shapes");
  }
  EvaluateInto(
      terms_, x.rows(), [&](int v) { return v < nx ? x.col(v) : u.col(v - nx); }, theta);
}

Eigen::VectorXd FeatureLibrary::EvaluatePoint(const Eigen::VectorXd& z) const {
  Eigen::MatrixXd theta;
  Evaluate(Eigen::MatrixXd(z.transpose()), &theta);
  return theta.row(0).transpose();
}

Eigen::MatrixXd FeatureLibrary::Jacobian(const Eigen::VectorXd& z) const {
  if (z.size() != num_variables()) {
    throw Error(ErrorCode::kInternal, "FeatureLibrary::Jacobian: wrong number of variables");
  }
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(size(), num_variables());
  std::vector<double> value, slope, before;
  for (size_t j = 0; j < terms_.size(); ++j) {
    const std::vector<Factor>& factors = terms_[j].factors;
    const size_t m = factors.size();
    value.resize(m);
    slope.resize(m);
    for (size_t i = 0; i < m; ++i) {
      const Factor& f = factors[i];
      const double x = z(f.var);
      switch (f.kind) {
        case Factor::Kind::kPower: {
          double lower = 1.0;  // x^(p−1)
          for (int k = 1; k < f.power; ++k) lower *= x;
          value[i] = lower * x;
          slope[i] = f.power * lower;
          break;
        }
        case Factor::Kind::kSin:
          value[i] = std::sin(x);
          slope[i] = std::cos(x);
          break;
        case Factor::Kind::kCos:
          value[i] = std::cos(x);
          slope[i] = -std::sin(x);
          break;
      }
    }
    // d(Π v_i) = Σ_i slope_i · Π_{k<i} v_k · Π_{k>i} v_k: prefix and suffix products.
    before.resize(m);
    double prefix = 1.0;
    for (size_t i = 0; i < m; ++i) {
      before[i] = prefix;
      prefix *= value[i];
    }
    double suffix = 1.0;
    for (size_t i = m; i-- > 0;) {
      jac(static_cast<Eigen::Index>(j), factors[i].var) += slope[i] * before[i] * suffix;
      suffix *= value[i];
    }
  }
  return jac;
}

}  // namespace sindyrl
