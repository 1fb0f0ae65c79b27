#include "export/model_code.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

namespace sindyrl {
namespace {

// scale · Π factors; a model's equation or a Jacobian entry is a sum of these.
struct Product {
  double scale = 1.0;
  std::vector<Factor> factors;
};
using Sum = std::vector<Product>;

// ∂/∂z_v of Π factors, by the product rule: one product per factor of z_v (a term may hold
// z_v more than once, as in sin(th)*th).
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

struct Expressions {
  int nx = 0, nu = 0;
  std::vector<Sum> f;    // nx
  std::vector<Sum> jac;  // nx × (nx + nu), row-major: ∂f_i/∂z_v
  int nonzero = 0;
  int features = 0;
};

Expressions Build(const SparseModel& model) {
  Expressions e;
  e.nx = model.state_dim();
  e.nu = model.action_dim();
  const int nv = e.nx + e.nu;
  const Eigen::MatrixXd& xi = model.coefficients();
  const std::vector<Term>& terms = model.library().terms();
  e.features = static_cast<int>(terms.size());
  e.f.resize(static_cast<size_t>(e.nx));
  e.jac.resize(static_cast<size_t>(e.nx * nv));
  for (int i = 0; i < e.nx; ++i) {
    for (int j = 0; j < e.features; ++j) {
      const double c = xi(i, j);
      if (c == 0.0) continue;
      ++e.nonzero;
      const std::vector<Factor>& factors = terms[static_cast<size_t>(j)].factors;
      e.f[static_cast<size_t>(i)].push_back({c, factors});
      for (int v = 0; v < nv; ++v) {
        for (Product& d : Differentiate(factors, v)) {
          d.scale *= c;
          e.jac[static_cast<size_t>(i * nv + v)].push_back(std::move(d));
        }
      }
    }
  }
  return e;
}

// %.17g: a C and Python literal that reads back as the same double.
std::string Number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s = buf;
  if (s.find_first_of(".en") == std::string::npos) s += ".0";  // a double, not an int
  return s;
}

std::string Variable(const Expressions& e, int v, CodeLanguage lang) {
  const bool state = v < e.nx;
  const std::string index = std::to_string(state ? v : v - e.nx);
  if (lang == CodeLanguage::kPython) return std::string(state ? "x" : "u") + "[:, " + index + "]";
  return std::string(state ? "x" : "u") + "[" + index + "]";
}

std::string CodeFactors(const Expressions& e, const std::vector<Factor>& factors,
                        CodeLanguage lang) {
  const std::string sin = lang == CodeLanguage::kPython ? "np.sin(" : "sin(";
  const std::string cos = lang == CodeLanguage::kPython ? "np.cos(" : "cos(";
  std::string out;
  auto append = [&](const std::string& s) {
    if (!out.empty()) out += " * ";
    out += s;
  };
  for (const Factor& f : factors) {
    const std::string v = Variable(e, f.var, lang);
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

std::string CodeSum(const Expressions& e, const Sum& sum, CodeLanguage lang) {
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
    if (!p.factors.empty()) out += " * " + CodeFactors(e, p.factors, lang);
  }
  return out;
}

struct Header {
  std::vector<std::string> lines;
};

Header Describe(const SparseModel& model, const ModelCodeInfo& info, const Expressions& e) {
  const std::vector<std::string>& names = model.library().variable_names();
  auto list = [&](int from, int to) {
    std::string s;
    for (int v = from; v < to; ++v) {
      s += (s.empty() ? "" : ", ") + names[static_cast<size_t>(v)];
    }
    return s;
  };
  Header h;
  const bool discrete = model.time() == ModelTime::kDiscrete;
  h.lines.push_back("sindyrld model version " + std::to_string(info.version) + ", kind " +
                    model.kind() + ", " +
                    (discrete ? "discrete: f is the next state, x[k+1] = f(x[k], u[k])"
                              : "continuous: dx/dt = f(x, u)"));
  if (model.ensemble_size() > 0) {
    h.lines.push_back(
        "ensemble of " + std::to_string(model.ensemble_size()) + " members: the served (" +
        (info.aggregate.empty() ? std::string("aggregate") : info.aggregate) + ") coefficients");
  }
  h.lines.push_back("x (" + std::to_string(e.nx) + "): " + list(0, e.nx));
  h.lines.push_back("u (" + std::to_string(e.nu) + "): " + list(e.nx, e.nx + e.nu));
  h.lines.push_back(std::to_string(e.nonzero) + " nonzero terms of " +
                    std::to_string(e.nx * e.features) +
                    "; t is unused (the library has no time terms)");
  return h;
}

std::string ExportC(const SparseModel& model, const ModelCodeInfo& info, const Expressions& e) {
  const int nv = e.nx + e.nu;
  std::ostringstream os;
  os << "/*\n";
  for (const std::string& line : Describe(model, info, e).lines) os << " * " << line << "\n";
  os << " * f writes xdot[0.." << e.nx - 1 << "]"
     << (model.time() == ModelTime::kDiscrete ? " (the next state)" : "") << ".\n"
     << " * jacobian writes df/dx row-major " << e.nx << " x " << e.nx << " (dfdx[i*" << e.nx
     << " + j] = d f_i / d x_j)\n"
     << " * and df/du row-major " << e.nx << " x " << e.nu << " (dfdu[i*" << e.nu
     << " + j] = d f_i / d u_j), every entry (zeros too).\n"
     << " * C99, self-contained: needs only <math.h> (link with -lm).\n"
     << " */\n"
     << "#include <math.h>\n\n"
     << "void f(const double* x, const double* u, double t, double* xdot) {\n"
     << "  (void)x;\n  (void)u;\n  (void)t;\n";
  const std::vector<std::string>& names = model.library().variable_names();
  for (int i = 0; i < e.nx; ++i) {
    os << "  xdot[" << i << "] = " << CodeSum(e, e.f[static_cast<size_t>(i)], CodeLanguage::kC)
       << ";  /* " << names[static_cast<size_t>(i)] << " */\n";
  }
  os << "}\n\n"
     << "void jacobian(const double* x, const double* u, double t, double* dfdx, double* dfdu) "
        "{\n"
     << "  int k;\n  (void)x;\n  (void)u;\n  (void)t;\n"
     << "  for (k = 0; k < " << e.nx * e.nx << "; ++k) dfdx[k] = 0.0;\n"
     << "  for (k = 0; k < " << e.nx * e.nu << "; ++k) dfdu[k] = 0.0;\n";
  for (int i = 0; i < e.nx; ++i) {
    for (int v = 0; v < nv; ++v) {
      const Sum& s = e.jac[static_cast<size_t>(i * nv + v)];
      if (s.empty()) continue;
      const bool state = v < e.nx;
      const int index = state ? i * e.nx + v : i * e.nu + (v - e.nx);
      os << "  " << (state ? "dfdx[" : "dfdu[") << index
         << "] = " << CodeSum(e, s, CodeLanguage::kC) << ";  /* d " << names[static_cast<size_t>(i)]
         << " / d " << names[static_cast<size_t>(v)] << " */\n";
    }
  }
  os << "}\n";
  return os.str();
}

std::string ExportPython(const SparseModel& model, const ModelCodeInfo& info,
                         const Expressions& e) {
  const int nv = e.nx + e.nu;
  const std::vector<std::string>& names = model.library().variable_names();
  std::ostringstream os;
  for (const std::string& line : Describe(model, info, e).lines) os << "# " << line << "\n";
  os << "# f(x, u, t): x of shape (n, " << e.nx << "), u of shape (n, " << e.nu << ") -> (n, "
     << e.nx << ")" << (model.time() == ModelTime::kDiscrete ? ", the next states" : "")
     << "; 1-D x and u are one row.\n"
     << "# jacobian(x, u, t) -> (dfdx of shape (n, " << e.nx << ", " << e.nx
     << "), dfdu of shape (n, " << e.nx << ", " << e.nu
     << ")), dfdx[r, i, j] = d f_i / d x_j at row r.\n"
     << "import numpy as np\n\n\n"
     << "def _rows(x, u):\n"
     << "    x = np.asarray(x, dtype=float)\n"
     << "    u = np.asarray(u, dtype=float)\n"
     << "    one = x.ndim == 1\n"
     << "    x = x.reshape(1, -1) if one else x\n"
     << "    u = u.reshape(1, -1) if u.ndim == 1 else u\n"
     << "    if x.shape[1] != " << e.nx << " or u.shape[1] != " << e.nu
     << " or u.shape[0] != x.shape[0]:\n"
     << "        raise ValueError(\"x must have " << e.nx << " and u " << e.nu
     << " columns, with as many rows\")\n"
     << "    return x, u, one\n\n\n"
     << "def f(x, u, t=0.0):\n"
     << "    x, u, one = _rows(x, u)\n"
     << "    xdot = np.zeros((x.shape[0], " << e.nx << "))\n";
  for (int i = 0; i < e.nx; ++i) {
    const Sum& s = e.f[static_cast<size_t>(i)];
    if (s.empty()) continue;
    os << "    xdot[:, " << i << "] = " << CodeSum(e, s, CodeLanguage::kPython) << "  # "
       << names[static_cast<size_t>(i)] << "\n";
  }
  os << "    return xdot[0] if one else xdot\n\n\n"
     << "def jacobian(x, u, t=0.0):\n"
     << "    x, u, one = _rows(x, u)\n"
     << "    dfdx = np.zeros((x.shape[0], " << e.nx << ", " << e.nx << "))\n"
     << "    dfdu = np.zeros((x.shape[0], " << e.nx << ", " << e.nu << "))\n";
  for (int i = 0; i < e.nx; ++i) {
    for (int v = 0; v < nv; ++v) {
      const Sum& s = e.jac[static_cast<size_t>(i * nv + v)];
      if (s.empty()) continue;
      const bool state = v < e.nx;
      os << "    " << (state ? "dfdx[:, " : "dfdu[:, ") << i << ", " << (state ? v : v - e.nx)
         << "] = " << CodeSum(e, s, CodeLanguage::kPython) << "  # d "
         << names[static_cast<size_t>(i)] << " / d " << names[static_cast<size_t>(v)] << "\n";
    }
  }
  os << "    return (dfdx[0], dfdu[0]) if one else (dfdx, dfdu)\n";
  return os.str();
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

std::string ExportLatex(const SparseModel& model, const ModelCodeInfo& info, const Expressions& e) {
  const std::vector<std::string>& names = model.library().variable_names();
  const bool discrete = model.time() == ModelTime::kDiscrete;
  std::ostringstream os;
  for (const std::string& line : Describe(model, info, e).lines) os << "% " << line << "\n";
  os << "% coefficients to 6 significant digits; lang=c or lang=python has them exactly\n"
     << "\\begin{aligned}\n";
  for (int i = 0; i < e.nx; ++i) {
    const std::string& name = names[static_cast<size_t>(i)];
    os << (discrete ? LatexName(name) + "_{k+1}" : "\\dot{" + LatexName(name) + "}") << " &= ";
    const Sum& s = e.f[static_cast<size_t>(i)];
    if (s.empty()) os << "0";
    bool first = true;
    for (const Product& p : s) {
      const bool negative = std::signbit(p.scale);
      os << (first ? (negative ? "-" : "") : (negative ? " - " : " + "));
      first = false;
      const std::string factors = LatexFactors(p.factors, names, discrete);
      os << LatexNumber(std::abs(p.scale)) << (factors.empty() ? "" : "\\," + factors);
    }
    os << (i + 1 < e.nx ? " \\\\\n" : "\n");
  }
  os << "\\end{aligned}\n";
  return os.str();
}

}  // namespace

const char* CodeLanguageName(CodeLanguage lang) {
  switch (lang) {
    case CodeLanguage::kC:
      return "c";
    case CodeLanguage::kPython:
      return "python";
    case CodeLanguage::kLatex:
      return "latex";
  }
  return "c";
}

std::optional<CodeLanguage> ParseCodeLanguage(std::string_view name) {
  for (CodeLanguage l : {CodeLanguage::kC, CodeLanguage::kPython, CodeLanguage::kLatex}) {
    if (name == CodeLanguageName(l)) return l;
  }
  return std::nullopt;
}

std::string ExportModelCode(const SparseModel& model, const ModelCodeInfo& info,
                            CodeLanguage lang) {
  const Expressions e = Build(model);
  switch (lang) {
    case CodeLanguage::kC:
      return ExportC(model, info, e);
    case CodeLanguage::kPython:
      return ExportPython(model, info, e);
    case CodeLanguage::kLatex:
      return ExportLatex(model, info, e);
  }
  return {};
}

}  // namespace sindyrl
