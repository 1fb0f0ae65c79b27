// ExportModelCode for a mass-matrix model M(q)·ẇ = r(q, w, u) (model_code.hpp): the same
// functions and layouts as the explicit export, from the same term sums and derivatives.

#include <sstream>
#include <vector>

#include "export/code_writer.hpp"
#include "export/model_code.hpp"

namespace sindyrl {
namespace {

using code::CodeSum;
using code::Sum;

// M's off-diagonal entries, r and the kinematic rows as sums of their nonzero terms, and each
// one's derivative by every variable z_v of z = (x, u).
struct MassExpressions {
  int nx = 0, nu = 0, nv = 0, nz = 0;
  std::vector<int> velocity;     // nv: the state of velocity i
  std::vector<Sum> m;            // nv × nv row-major; the diagonal (fixed at 1) empty
  std::vector<Sum> dm;           // ∂M_ij/∂z_v at (i·nv + j)·nz + v
  std::vector<Sum> r;            // nv
  std::vector<Sum> dr;           // ∂r_i/∂z_v at i·nz + v
  std::vector<Sum> kinematics;   // nx: a coordinate state's derivative; empty for a velocity
  std::vector<Sum> dkinematics;  // ∂/∂z_v at s·nz + v
  int mass_nonzero = 0, force_nonzero = 0;
  int mass_candidates = 0, force_candidates = 0;

  size_t At(int row, int v) const { return static_cast<size_t>(row * nz + v); }
};

Factor Var(int v) { return {Factor::Kind::kPower, v, 1}; }

// state' = sign · Π factors, exactly (the coefficients are ±1, not fitted).
void AddKinematic(MassExpressions* e, int state, double sign, std::vector<Factor> factors) {
  const std::vector<Term> term{{std::move(factors), ""}};
  code::AddTerms(Eigen::RowVectorXd::Constant(1, sign), term, e->nz,
                 &e->kinematics[static_cast<size_t>(state)], &e->dkinematics[e->At(state, 0)]);
}

MassExpressions Build(const MassMatrixModel& model) {
  const MassMatrixBasis& b = model.basis();
  MassExpressions e;
  e.nx = b.state_dim();
  e.nu = b.action_dim();
  e.nv = b.nv();
  e.nz = e.nx + e.nu;
  const int k = b.trig_size();
  const size_t nv = static_cast<size_t>(e.nv);
  e.m.resize(nv * nv);
  e.dm.resize(nv * nv * static_cast<size_t>(e.nz));
  e.r.resize(nv);
  e.dr.resize(nv * static_cast<size_t>(e.nz));
  e.kinematics.resize(static_cast<size_t>(e.nx));
  e.dkinematics.resize(static_cast<size_t>(e.nx * e.nz));
  e.mass_candidates = e.nv * (e.nv - 1) * k;
  e.force_candidates = e.nv * b.force_size();
  for (int i = 0; i < e.nv; ++i) {
    e.velocity.push_back(b.velocity(i));
    for (int j = 0; j < e.nv; ++j) {
      if (j == i) continue;
      const size_t ij = static_cast<size_t>(i * e.nv + j);
      e.mass_nonzero +=
          code::AddTerms(model.mass_coefficients().row(i).segment(j * k, k), b.trig().terms(), e.nz,
                         &e.m[ij], &e.dm[ij * static_cast<size_t>(e.nz)]);
    }
    e.force_nonzero += code::AddTerms(model.coefficients().row(b.velocity(i)), b.force().terms(),
                                      e.nz, &e.r[static_cast<size_t>(i)], &e.dr[e.At(i, 0)]);
  }
  for (int i = 0; i < e.nv; ++i) {
    const Coordinate& c = b.mechanics().coordinates[static_cast<size_t>(i)];
    const int w = b.velocity(i);
    if (!c.angle) {
      AddKinematic(&e, c.index, 1.0, {Var(w)});
      continue;
    }
    AddKinematic(&e, c.angle->cos_index, -1.0, {Var(c.angle->sin_index), Var(w)});
    AddKinematic(&e, c.angle->sin_index, 1.0, {Var(c.angle->cos_index), Var(w)});
  }
  return e;
}

std::vector<std::string> Describe(const MassMatrixModel& model, const ModelCodeInfo& info,
                                  const MassExpressions& e) {
  const std::vector<std::string>& names = model.basis().trig().variable_names();
  std::vector<std::string> lines =
      code::DescribeModel(info, model.kind(), false, model.ensemble_size(), names, e.nx, e.nu);
  std::vector<std::string> velocities;
  for (int v : e.velocity) velocities.push_back(names[static_cast<size_t>(v)]);
  lines.push_back("form mass_matrix: M(q) wdot = r(q, w, u) with M_ii = 1, solved for the");
  lines.push_back("velocities' wdot at each point; the coordinates' rows are exact kinematics");
  lines.push_back("velocities (" + std::to_string(e.nv) +
                  "): " + code::NameList(velocities, 0, e.nv));
  lines.push_back(std::to_string(e.mass_nonzero + e.force_nonzero) + " nonzero terms of " +
                  std::to_string(e.mass_candidates + e.force_candidates) +
                  " (M: " + std::to_string(e.mass_nonzero) + " of " +
                  std::to_string(e.mass_candidates) + ", r: " + std::to_string(e.force_nonzero) +
                  " of " + std::to_string(e.force_candidates) + "); t is unused");
  return lines;
}

// ---- C ----

// The solver every f and jacobian shares: no library beyond <math.h>.
const char* kCSolver =
    R"(/* In place, a (n x n, row-major) = P^T L U by partial pivoting (the largest |a| of each
 * column below the diagonal); piv[i] is the row of the original a now at row i. */
static void sindyrl_lu_factor(int n, double* a, int* piv) {
  int i, j, k, p;
  for (i = 0; i < n; ++i) piv[i] = i;
  for (k = 0; k < n; ++k) {
    p = k;
    for (i = k + 1; i < n; ++i) {
      if (fabs(a[i * n + k]) > fabs(a[p * n + k])) p = i;
    }
    if (p != k) {
      for (j = 0; j < n; ++j) {
        const double s = a[k * n + j];
        a[k * n + j] = a[p * n + j];
        a[p * n + j] = s;
      }
      i = piv[k];
      piv[k] = piv[p];
      piv[p] = i;
    }
    for (i = k + 1; i < n; ++i) {
      const double l = a[i * n + k] / a[k * n + k];
      a[i * n + k] = l;
      for (j = k + 1; j < n; ++j) a[i * n + j] -= l * a[k * n + j];
    }
  }
}

/* y = A^-1 b from sindyrl_lu_factor's a and piv. */
static void sindyrl_lu_solve(int n, const double* a, const int* piv, const double* b, double* y) {
  int i, j;
  for (i = 0; i < n; ++i) {
    double s = b[piv[i]];
    for (j = 0; j < i; ++j) s -= a[i * n + j] * y[j];
    y[i] = s;
  }
  for (i = n - 1; i >= 0; --i) {
    double s = y[i];
    for (j = i + 1; j < n; ++j) s -= a[i * n + j] * y[j];
    y[i] = s / a[i * n + i];
  }
}

)";

void WriteCSystem(const MassExpressions& e, const std::vector<std::string>& names,
                  std::ostream& os) {
  os << "/* M (row-major " << e.nv << " x " << e.nv << ") and r at (x, u). */\n"
     << "static void sindyrl_system(const double* x, const double* u, double* m, double* r) {\n"
     << "  (void)x;\n  (void)u;\n";
  for (int i = 0; i < e.nv; ++i) {
    for (int j = 0; j < e.nv; ++j) {
      const Sum& s = e.m[static_cast<size_t>(i * e.nv + j)];
      os << "  m[" << i * e.nv + j
         << "] = " << (i == j ? "1.0" : CodeSum(e.nx, s, CodeLanguage::kC)) << ";";
      if (i != j) {
        os << "  /* M[" << names[static_cast<size_t>(e.velocity[static_cast<size_t>(i)])] << "]["
           << names[static_cast<size_t>(e.velocity[static_cast<size_t>(j)])] << "] */";
      }
      os << "\n";
    }
  }
  for (int i = 0; i < e.nv; ++i) {
    os << "  r[" << i << "] = " << CodeSum(e.nx, e.r[static_cast<size_t>(i)], CodeLanguage::kC)
       << ";  /* " << names[static_cast<size_t>(e.velocity[static_cast<size_t>(i)])] << " */\n";
  }
  os << "}\n\n";
}

// The velocity whose state is s, or −1 for a coordinate's state.
int VelocityOf(const MassExpressions& e, int s) {
  for (int i = 0; i < e.nv; ++i) {
    if (e.velocity[static_cast<size_t>(i)] == s) return i;
  }
  return -1;
}

void WriteCF(const MassExpressions& e, const std::vector<std::string>& names, std::ostream& os) {
  os << "void f(const double* x, const double* u, double t, double* xdot) {\n"
     << "  double m[" << e.nv * e.nv << "], r[" << e.nv << "], w[" << e.nv << "];\n"
     << "  int piv[" << e.nv << "];\n"
     << "  (void)t;\n"
     << "  sindyrl_system(x, u, m, r);\n"
     << "  sindyrl_lu_factor(" << e.nv << ", m, piv);\n"
     << "  sindyrl_lu_solve(" << e.nv << ", m, piv, r, w);\n";
  for (int s = 0; s < e.nx; ++s) {
    const int i = VelocityOf(e, s);
    os << "  xdot[" << s << "] = "
       << (i >= 0 ? "w[" + std::to_string(i) + "]"
                  : CodeSum(e.nx, e.kinematics[static_cast<size_t>(s)], CodeLanguage::kC))
       << ";  /* " << names[static_cast<size_t>(s)] << " */\n";
  }
  os << "}\n\n";
}

// g = ∂r/∂z − (∂M/∂z)·ẇ, the right-hand sides of M·∂ẇ/∂z = g, one line per nonzero part; the
// target is "g[i*nz + v]" in C, "g[:, i, v]" in NumPy.
void WriteG(const MassExpressions& e, const std::vector<std::string>& names, CodeLanguage lang,
            std::ostream& os) {
  const bool py = lang == CodeLanguage::kPython;
  const std::string indent = py ? "    " : "  ", end = py ? "" : ";";
  auto name = [&](int v) { return names[static_cast<size_t>(v)]; };
  auto w = [&](int j) {
    return py ? "w[:, " + std::to_string(j) + "]" : "w[" + std::to_string(j) + "]";
  };
  for (int i = 0; i < e.nv; ++i) {
    const std::string row = name(e.velocity[static_cast<size_t>(i)]);
    for (int v = 0; v < e.nz; ++v) {
      const std::string g = py ? "g[:, " + std::to_string(i) + ", " + std::to_string(v) + "]"
                               : "g[" + std::to_string(i * e.nz + v) + "]";
      const Sum& dr = e.dr[e.At(i, v)];
      if (!dr.empty()) {
        os << indent << g << " = " << CodeSum(e.nx, dr, lang) << end
           << (py ? "  # d r_" : "  /* d r_") << row << " / d " << name(v) << (py ? "\n" : " */\n");
      }
      for (int j = 0; j < e.nv; ++j) {
        const Sum& dm = e.dm[static_cast<size_t>((i * e.nv + j) * e.nz + v)];
        if (dm.empty()) continue;
        os << indent << g << " -= (" << CodeSum(e.nx, dm, lang) << ") * " << w(j) << end
           << (py ? "  # d M[" : "  /* d M[") << row << "]["
           << name(e.velocity[static_cast<size_t>(j)]) << "] / d " << name(v)
           << (py ? "\n" : " */\n");
      }
    }
  }
}

// The kinematic rows' exact derivatives into dfdx and dfdu.
void WriteKinematicJacobian(const MassExpressions& e, const std::vector<std::string>& names,
                            CodeLanguage lang, std::ostream& os) {
  const bool py = lang == CodeLanguage::kPython;
  for (int s = 0; s < e.nx; ++s) {
    for (int v = 0; v < e.nz; ++v) {
      const Sum& d = e.dkinematics[e.At(s, v)];
      if (d.empty()) continue;
      const bool state = v < e.nx;
      const int col = state ? v : v - e.nx;
      os << (py ? "    " : "  ") << (state ? "dfdx" : "dfdu");
      if (py) {
        os << "[:, " << s << ", " << col << "]";
      } else {
        os << "[" << s * (state ? e.nx : e.nu) + col << "]";
      }
      os << " = " << CodeSum(e.nx, d, lang) << (py ? "  # d " : ";  /* d ")
         << names[static_cast<size_t>(s)] << " / d " << names[static_cast<size_t>(v)]
         << (py ? "\n" : " */\n");
    }
  }
}

void WriteCJacobian(const MassExpressions& e, const std::vector<std::string>& names,
                    std::ostream& os) {
  const int nv = e.nv, nz = e.nz;
  os << "void jacobian(const double* x, const double* u, double t, double* dfdx, double* dfdu) "
        "{\n"
     << "  static const int velocity[" << nv << "] = {";
  for (int i = 0; i < nv; ++i) os << (i ? ", " : "") << e.velocity[static_cast<size_t>(i)];
  os << "};\n"
     << "  double m[" << nv * nv << "], r[" << nv << "], w[" << nv << "], g[" << nv * nz
     << "], col[" << nv << "], dw[" << nv << "];\n"
     << "  int piv[" << nv << "], i, k;\n"
     << "  (void)t;\n"
     << "  sindyrl_system(x, u, m, r);\n"
     << "  sindyrl_lu_factor(" << nv << ", m, piv);\n"
     << "  sindyrl_lu_solve(" << nv << ", m, piv, r, w);\n"
     << "  for (k = 0; k < " << e.nx * e.nx << "; ++k) dfdx[k] = 0.0;\n"
     << "  for (k = 0; k < " << e.nx * e.nu << "; ++k) dfdu[k] = 0.0;\n"
     << "  /* g[i*" << nz << " + v] = d r_i / d z_v - sum_j (d M_ij / d z_v) w_j over z = (x, u):"
     << " M dw/dz = g */\n"
     << "  for (k = 0; k < " << nv * nz << "; ++k) g[k] = 0.0;\n";
  WriteG(e, names, CodeLanguage::kC, os);
  os << "  for (k = 0; k < " << nz << "; ++k) {\n"
     << "    for (i = 0; i < " << nv << "; ++i) col[i] = g[i * " << nz << " + k];\n"
     << "    sindyrl_lu_solve(" << nv << ", m, piv, col, dw);\n"
     << "    for (i = 0; i < " << nv << "; ++i) {\n"
     << "      if (k < " << e.nx << ") {\n"
     << "        dfdx[velocity[i] * " << e.nx << " + k] = dw[i];\n"
     << "      } else {\n"
     << "        dfdu[velocity[i] * " << e.nu << " + k - " << e.nx << "] = dw[i];\n"
     << "      }\n"
     << "    }\n"
     << "  }\n";
  WriteKinematicJacobian(e, names, CodeLanguage::kC, os);
  os << "}\n";
}

std::string ExportC(const MassMatrixModel& model, const ModelCodeInfo& info,
                    const MassExpressions& e) {
  const std::vector<std::string>& names = model.basis().trig().variable_names();
  std::ostringstream os;
  os << "/*\n";
  for (const std::string& line : Describe(model, info, e)) os << " * " << line << "\n";
  os << " * f writes xdot[0.." << e.nx - 1 << "].\n"
     << " * jacobian writes df/dx row-major " << e.nx << " x " << e.nx << " (dfdx[i*" << e.nx
     << " + j] = d f_i / d x_j)\n"
     << " * and df/du row-major " << e.nx << " x " << e.nu << " (dfdu[i*" << e.nu
     << " + j] = d f_i / d u_j), every entry (zeros too).\n"
     << " * C99, self-contained: needs only <math.h> (link with -lm).\n"
     << " */\n"
     << "#include <math.h>\n\n"
     << kCSolver;
  WriteCSystem(e, names, os);
  WriteCF(e, names, os);
  WriteCJacobian(e, names, os);
  return os.str();
}

// ---- Python ----

void WritePythonSystem(const MassExpressions& e, const std::vector<std::string>& names,
                       std::ostream& os) {
  auto velocity = [&](int i) {
    return names[static_cast<size_t>(e.velocity[static_cast<size_t>(i)])];
  };
  os << "def _system(x, u):\n"
     << "    \"\"\"M of shape (n, " << e.nv << ", " << e.nv << ") and w = M^-1 r of shape (n, "
     << e.nv << ") at each row.\"\"\"\n"
     << "    m = np.zeros((x.shape[0], " << e.nv << ", " << e.nv << "))\n"
     << "    r = np.zeros((x.shape[0], " << e.nv << "))\n";
  for (int i = 0; i < e.nv; ++i) {
    for (int j = 0; j < e.nv; ++j) {
      const Sum& s = e.m[static_cast<size_t>(i * e.nv + j)];
      if (i == j) {
        os << "    m[:, " << i << ", " << i << "] = 1.0\n";
      } else if (!s.empty()) {
        os << "    m[:, " << i << ", " << j << "] = " << CodeSum(e.nx, s, CodeLanguage::kPython)
           << "  # M[" << velocity(i) << "][" << velocity(j) << "]\n";
      }
    }
  }
  for (int i = 0; i < e.nv; ++i) {
    const Sum& s = e.r[static_cast<size_t>(i)];
    if (s.empty()) continue;
    os << "    r[:, " << i << "] = " << CodeSum(e.nx, s, CodeLanguage::kPython) << "  # "
       << velocity(i) << "\n";
  }
  os << "    w = np.linalg.solve(m, r[:, :, None])[:, :, 0]\n"
     << "    return m, w\n\n\n";
}

std::string ExportPython(const MassMatrixModel& model, const ModelCodeInfo& info,
                         const MassExpressions& e) {
  const std::vector<std::string>& names = model.basis().trig().variable_names();
  std::ostringstream os;
  for (const std::string& line : Describe(model, info, e)) os << "# " << line << "\n";
  os << "# f(x, u, t): x of shape (n, " << e.nx << "), u of shape (n, " << e.nu << ") -> (n, "
     << e.nx << "); 1-D x and u are one row.\n"
     << "# jacobian(x, u, t) -> (dfdx of shape (n, " << e.nx << ", " << e.nx
     << "), dfdu of shape (n, " << e.nx << ", " << e.nu
     << ")), dfdx[r, i, j] = d f_i / d x_j at row r.\n"
     << "import numpy as np\n\n"
     << "_VELOCITIES = [";
  for (int i = 0; i < e.nv; ++i) os << (i ? ", " : "") << e.velocity[static_cast<size_t>(i)];
  os << "]  # the velocities' states, in mechanics order\n\n\n"
     << code::PythonRows(e.nx, e.nu) << "\n\n";
  WritePythonSystem(e, names, os);
  os << "def f(x, u, t=0.0):\n"
     << "    x, u, one = _rows(x, u)\n"
     << "    _, w = _system(x, u)\n"
     << "    xdot = np.zeros((x.shape[0], " << e.nx << "))\n";
  for (int s = 0; s < e.nx; ++s) {
    const int i = VelocityOf(e, s);
    const Sum& k = e.kinematics[static_cast<size_t>(s)];
    if (i < 0 && k.empty()) continue;
    os << "    xdot[:, " << s << "] = "
       << (i >= 0 ? "w[:, " + std::to_string(i) + "]" : CodeSum(e.nx, k, CodeLanguage::kPython))
       << "  # " << names[static_cast<size_t>(s)] << "\n";
  }
  os << "    return xdot[0] if one else xdot\n\n\n"
     << "def jacobian(x, u, t=0.0):\n"
     << "    x, u, one = _rows(x, u)\n"
     << "    m, w = _system(x, u)\n"
     << "    # g[:, i, v] = d r_i / d z_v - sum_j (d M_ij / d z_v) w_j over z = (x, u): "
        "M dw/dz = g\n"
     << "    g = np.zeros((x.shape[0], " << e.nv << ", " << e.nz << "))\n";
  WriteG(e, names, CodeLanguage::kPython, os);
  os << "    dw = np.linalg.solve(m, g)\n"
     << "    dfdx = np.zeros((x.shape[0], " << e.nx << ", " << e.nx << "))\n"
     << "    dfdu = np.zeros((x.shape[0], " << e.nx << ", " << e.nu << "))\n"
     << "    dfdx[:, _VELOCITIES, :] = dw[:, :, :" << e.nx << "]\n"
     << "    dfdu[:, _VELOCITIES, :] = dw[:, :, " << e.nx << ":]\n";
  WriteKinematicJacobian(e, names, CodeLanguage::kPython, os);
  os << "    return (dfdx[0], dfdu[0]) if one else (dfdx, dfdu)\n";
  return os.str();
}

// ---- LaTeX ----

std::string ExportLatex(const MassMatrixModel& model, const ModelCodeInfo& info,
                        const MassExpressions& e) {
  const std::vector<std::string>& names = model.basis().trig().variable_names();
  auto dot = [&](int s) { return "\\dot{" + code::LatexName(names[static_cast<size_t>(s)]) + "}"; };
  std::ostringstream os;
  for (const std::string& line : Describe(model, info, e)) os << "% " << line << "\n";
  os << "% coefficients to 6 significant digits; lang=c or lang=python has them exactly\n"
     << "% a velocity's row is M's row times wdot = r (implicit); a coordinate's is exact\n"
     << "\\begin{aligned}\n";
  for (int s = 0; s < e.nx; ++s) {
    const int i = VelocityOf(e, s);
    os << dot(s);
    if (i < 0) {
      os << " &= " << code::LatexSum(e.kinematics[static_cast<size_t>(s)], names, false, true);
    } else {
      for (int j = 0; j < e.nv; ++j) {
        for (const code::Product& p : e.m[static_cast<size_t>(i * e.nv + j)]) {
          os << code::LatexProduct(p, names, false, false) << "\\,"
             << dot(e.velocity[static_cast<size_t>(j)]);
        }
      }
      os << " &= " << code::LatexSum(e.r[static_cast<size_t>(i)], names, false);
    }
    os << (s + 1 < e.nx ? " \\\\\n" : "\n");
  }
  os << "\\end{aligned}\n";
  return os.str();
}

}  // namespace

std::string ExportModelCode(const MassMatrixModel& model, const ModelCodeInfo& info,
                            CodeLanguage lang) {
  const MassExpressions e = Build(model);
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
