#include "export/code_writer.hpp"

#include <cmath>
#include <cstdio>

namespace sindyrl::code {

std::vector<Product> Differentiate(const std::vector<Factor>& factors, int v) {
  std::vector<Product> out;
  for (size_t i = 0; i < factors.size(); ++i) {
    if (factors[i].var != v) continue;
    Product p;
    for (size_t j = 0; j < factors.size(); ++j) {
      if (j != i) {
        p.factors.push_back(factors[j]);
        continue;
      }
      const Factor& f = factors[i];
      switch (f.kind) {
        case Factor::Kind::kPower:
          p.scale = f.power;
          if (f.power > 1) p.factors.push_back({Factor::Kind::kPower, v, f.power - 1});
          break;
        case Factor::Kind::kSin:
          p.factors.push_back({Factor::Kind::kCos, v, 1});
          break;
        case Factor::Kind::kCos:
          p.scale = -1.0;
          p.factors.push_back({Factor::Kind::kSin, v, 1});
          break;
      }
    }
    out.push_back(std::move(p));
  }
  return out;
}

int AddTerms(const Eigen::Ref<const Eigen::RowVectorXd>& c, const std::vector<Term>& terms, int nz,
             Sum* value, Sum* derivatives) {
  int nonzero = 0;
  for (Eigen::Index j = 0; j < c.size(); ++j) {
    if (c(j) == 0.0) continue;
    ++nonzero;
    const std::vector<Factor>& factors = terms[static_cast<size_t>(j)].factors;
    value->push_back({c(j), factors});
    for (int v = 0; v < nz; ++v) {
      for (Product& d : Differentiate(factors, v)) {
        d.scale *= c(j);
        derivatives[v].push_back(std::move(d));
      }
    }
  }
  return nonzero;
}

std::string Number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s = buf;
  if (s.find_first_of(".en") == std::string::npos) s += ".0";  // a double, not an int
  return s;
}

std::string Variable(int nx, int v, CodeLanguage lang) {
  const bool state = v < nx;
  const std::string index = std::to_string(state ? v : v - nx);
  if (lang == CodeLanguage::kPython) return std::string(state ? "x" : "u") + "[:, " + index + "]";
  return std::string(state ? "x" : "u") + "[" + index + "]";
}

namespace {

std::string CodeFactors(int nx, const std::vector<Factor>& factors, CodeLanguage lang) {
  const std::string sin = lang == CodeLanguage::kPython ? "np.sin(" : "sin(";
  const std::string cos = lang == CodeLanguage::kPython ? "np.cos(" : "cos(";
  std::string out;
  auto append = [&](const std::string& s) {
    if (!out.empty()) out += " * ";
    out += s;
  };
  for (const Factor& f : factors) {
    const std::string v = Variable(nx, f.var, lang);
    switch (f.kind) {
      case Factor::Kind::kSin:
        append(sin + v + ")");
        break;
      case Factor::Kind::kCos:
        append(cos + v + ")");
        break;
      case Factor::Kind::kPower:
        // Repeated products, as the daemon evaluates them; NumPy's ** on floats is pow().
        if (lang == CodeLanguage::kPython && f.power > 1) {
          append(v + "**" + std::to_string(f.power));
        } else {
          for (int k = 0; k < f.power; ++k) append(v);
        }
        break;
    }
  }
  return out;
}

}  // namespace

std::string CodeSum(int nx, const Sum& sum, CodeLanguage lang) {
  if (sum.empty()) return "0.0";
  std::string out;
  for (const Product& p : sum) {
    const bool negative = std::signbit(p.scale);
    if (out.empty()) {
      out += negative ? "-" : "";
    } else {
      out += negative ? " - " : " + ";
    }
    out += Number(std::abs(p.scale));
    if (!p.factors.empty()) out += " * " + CodeFactors(nx, p.factors, lang);
  }
  return out;
}

std::string NameList(const std::vector<std::string>& names, int from, int to) {
  std::string s;
  for (int v = from; v < to; ++v) s += (s.empty() ? "" : ", ") + names[static_cast<size_t>(v)];
  return s;
}

std::vector<std::string> DescribeModel(const ModelCodeInfo& info, const std::string& kind,
                                       bool discrete, int ensemble_size,
                                       const std::vector<std::string>& names, int nx, int nu) {
  std::vector<std::string> lines;
  lines.push_back("sindyrld model version " + std::to_string(info.version) + ", kind " + kind +
                  ", " +
                  (discrete ? "discrete: f is the next state, x[k+1] = f(x[k], u[k])"
                            : "continuous: dx/dt = f(x, u)"));
  if (ensemble_size > 0) {
    lines.push_back("ensemble of " + std::to_string(ensemble_size) + " members: the served (" +
                    (info.aggregate.empty() ? std::string("aggregate") : info.aggregate) +
                    ") coefficients");
  }
  lines.push_back("x (" + std::to_string(nx) + "): " + NameList(names, 0, nx));
  lines.push_back("u (" + std::to_string(nu) + "): " + NameList(names, nx, nx + nu));
  return lines;
}

std::string PythonRows(int nx, int nu) {
  return "def _rows(x, u):\n"
         "    x = np.asarray(x, dtype=float)\n"
         "    u = np.asarray(u, dtype=float)\n"
         "    one = x.ndim == 1\n"
         "    x = x.reshape(1, -1) if one else x\n"
         "    u = u.reshape(1, -1) if u.ndim == 1 else u\n"
         "    if x.shape[1] != " +
         std::to_string(nx) + " or u.shape[1] != " + std::to_string(nu) +
         " or u.shape[0] != x.shape[0]:\n"
         "        raise ValueError(\"x must have " +
         std::to_string(nx) + " and u " + std::to_string(nu) +
         " columns, with as many rows\")\n"
         "    return x, u, one\n";
}

// ---- LaTeX ----

std::string LatexName(const std::string& name) {
  std::string out = "\\mathrm{";
  for (char c : name) {
    if (c == '_') out += '\\';
    out += c;
  }
  return out + "}";
}

namespace {

// Six significant digits, a power of ten as "\cdot 10^{-5}".
std::string LatexNumber(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  std::string s = buf;
  const size_t e = s.find('e');
  if (e == std::string::npos) return s;
  const int exponent = std::stoi(s.substr(e + 1));
  return s.substr(0, e) + " \\cdot 10^{" + std::to_string(exponent) + "}";
}

std::string LatexVariable(const std::string& name, bool discrete) {
  return discrete ? LatexName(name) + "_{k}" : LatexName(name);
}

std::string LatexFactors(const std::vector<Factor>& factors, const std::vector<std::string>& names,
                         bool discrete) {
  std::string out;
  for (const Factor& f : factors) {
    if (!out.empty()) out += "\\,";
    const std::string v = LatexVariable(names[static_cast<size_t>(f.var)], discrete);
    switch (f.kind) {
      case Factor::Kind::kSin:
        out += "\\sin(" + v + ")";
        break;
      case Factor::Kind::kCos:
        out += "\\cos(" + v + ")";
        break;
      case Factor::Kind::kPower:
        out += f.power == 1 ? v : "{" + v + "}^{" + std::to_string(f.power) + "}";
        break;
    }
  }
  return out;
}

}  // namespace

std::string LatexProduct(const Product& p, const std::vector<std::string>& names, bool discrete,
                         bool first, bool unit) {
  const bool negative = std::signbit(p.scale);
  std::string out = first ? (negative ? "-" : "") : (negative ? " - " : " + ");
  const std::string factors = LatexFactors(p.factors, names, discrete);
  if (unit && std::abs(p.scale) == 1.0 && !factors.empty()) return out + factors;
  return out + LatexNumber(std::abs(p.scale)) + (factors.empty() ? "" : "\\," + factors);
}

std::string LatexSum(const Sum& sum, const std::vector<std::string>& names, bool discrete,
                     bool unit) {
  if (sum.empty()) return "0";
  std::string out;
  for (const Product& p : sum) out += LatexProduct(p, names, discrete, out.empty(), unit);
  return out;
}

}  // namespace sindyrl::code
