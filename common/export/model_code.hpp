#pragma once
// A sparse model (sindy, ls) written out as code: C99, NumPy or LaTeX. The generator reads
// the library's term structure and the served coefficients (an ensemble's aggregate), keeps
// only the nonzero terms and differentiates each term symbolically (product rule over its
// factors: x^p → p·x^(p−1), sin → cos, cos → −sin), so the Jacobians are exact, not
// differenced.
//
// C:      void f(const double* x, const double* u, double t, double* xdot) and
//         void jacobian(const double* x, const double* u, double t, double* dfdx, double* dfdu)
//         with dfdx row-major nx × nx, dfdu row-major nx × nu (row: output, column: input).
// Python: f(x, u, t=0.0) on x of shape (n, nx), u (n, nu) → (n, nx) (one row for 1-D inputs);
//         jacobian(x, u, t=0.0) → (dfdx (n, nx, nx), dfdu (n, nx, nu)).
// LaTeX:  one aligned equation per state with the session's names.
// A discrete model's f is the next state x[k+1] = f(x[k], u[k]); the leading comment says so.
//
// A mass-matrix model (model.form mass_matrix) has the same functions: f forms M(q) and r
// from their nonzero terms, solves M·ẇ = r (partial-pivot LU written into the C, batched
// np.linalg.solve in NumPy) and writes the coordinates' rows as the exact kinematics; its
// jacobian is ∂ẇ = M⁻¹·(∂r − ∂M·ẇ) from the same symbolic term derivatives, plus the
// kinematics' own. Its LaTeX writes each velocity row implicitly, ẇᵢ + Σ a·φ·ẇⱼ = rᵢ.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "mechanics/mass_matrix_model.hpp"
#include "model/sparse_model.hpp"

namespace sindyrl {

enum class CodeLanguage { kC, kPython, kLatex };
const char* CodeLanguageName(CodeLanguage lang);  // "c", "python", "latex"
std::optional<CodeLanguage> ParseCodeLanguage(std::string_view name);

struct ModelCodeInfo {
  int64_t version = 0;    // the model version, in the leading comment
  std::string aggregate;  // an ensemble's aggregate ("median"), said in the comment
};

// The model's variable names are its library's (states, then actions).
std::string ExportModelCode(const SparseModel& model, const ModelCodeInfo& info, CodeLanguage lang);
std::string ExportModelCode(const MassMatrixModel& model, const ModelCodeInfo& info,
                            CodeLanguage lang);

}  // namespace sindyrl
