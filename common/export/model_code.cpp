#include "export/model_code.hpp"

#include <sstream>
#include <vector>

#include "export/code_writer.hpp"

namespace sindyrl {
namespace {

using code::CodeSum;
using code::Product;
using code::Sum;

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
  const std::vector<Term>& terms = model.library().terms();
  e.features = static_cast<int>(terms.size());
  e.f.resize(static_cast<size_t>(e.nx));
  e.jac.resize(static_cast<size_t>(e.nx * nv));
  for (int i = 0; i < e.nx; ++i) {
    e.nonzero += code::AddTerms(model.coefficients().row(i), terms, nv,
                                &e.f[static_cast<size_t>(i)], &e.jac[static_cast<size_t>(i * nv)]);
  }
  return e;
}

struct Header {
  std::vector<std::string> lines;
};

Header Describe(const SparseModel& model, const ModelCodeInfo& info, const Expressions& e) {
  Header h;
  h.lines =
      code::DescribeModel(info, model.kind(), model.time() == ModelTime::kDiscrete,
                          model.ensemble_size(), model.library().variable_names(), e.nx, e.nu);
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
    os << "  xdot[" << i << "] = " << CodeSum(e.nx, e.f[static_cast<size_t>(i)], CodeLanguage::kC)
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
         << "] = " << CodeSum(e.nx, s, CodeLanguage::kC) << ";  /* d "
         << names[static_cast<size_t>(i)] << " / d " << names[static_cast<size_t>(v)] << " */\n";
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
     << code::PythonRows(e.nx, e.nu) << "\n\n"
     << "def f(x, u, t=0.0):\n"
     << "    x, u, one = _rows(x, u)\n"
     << "    xdot = np.zeros((x.shape[0], " << e.nx << "))\n";
  for (int i = 0; i < e.nx; ++i) {
    const Sum& s = e.f[static_cast<size_t>(i)];
    if (s.empty()) continue;
    os << "    xdot[:, " << i << "] = " << CodeSum(e.nx, s, CodeLanguage::kPython) << "  # "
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
         << "] = " << CodeSum(e.nx, s, CodeLanguage::kPython) << "  # d "
         << names[static_cast<size_t>(i)] << " / d " << names[static_cast<size_t>(v)] << "\n";
    }
  }
  os << "    return (dfdx[0], dfdu[0]) if one else (dfdx, dfdu)\n";
  return os.str();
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
    os << (discrete ? code::LatexName(name) + "_{k+1}" : "\\dot{" + code::LatexName(name) + "}")
       << " &= ";
    os << code::LatexSum(e.f[static_cast<size_t>(i)], names, discrete)
       << (i + 1 < e.nx ? " \\\\\n" : "\n");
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
