#pragma once
// The pieces both exports (explicit and mass-matrix, model_code.hpp) write their code from:
// sums of coefficient · Π factors, their symbolic derivatives, and how a sum reads in C,
// NumPy and LaTeX. Internal to common/export.

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "export/model_code.hpp"
#include "library/feature_library.hpp"

namespace sindyrl::code {

// scale · Π factors; a model's equation or a Jacobian entry is a sum of these.
struct Product {
  double scale = 1.0;
  std::vector<Factor> factors;
};
using Sum = std::vector<Product>;

// ∂/∂z_v of Π factors, by the product rule: one product per factor of z_v (a term may hold
// z_v more than once, as in sin(th)*th).
std::vector<Product> Differentiate(const std::vector<Factor>& factors, int v);

// Σ c_j·terms[j] over the nonzero c_j into *value, and its derivative by each of the nz
// variables into derivatives[0 .. nz−1]; the number of nonzero c_j.
int AddTerms(const Eigen::Ref<const Eigen::RowVectorXd>& c, const std::vector<Term>& terms, int nz,
             Sum* value, Sum* derivatives);

// %.17g: a C and Python literal that reads back as the same double.
std::string Number(double v);

// A variable (nx states first, then actions) in C ("x[2]", "u[0]") or NumPy ("x[:, 2]").
std::string Variable(int nx, int v, CodeLanguage lang);
// A sum in C or NumPy; "0.0" when empty.
std::string CodeSum(int nx, const Sum& sum, CodeLanguage lang);

// The leading comment's common lines: version, kind and time, the ensemble's aggregate, the
// state and action order. names: states, then actions.
std::vector<std::string> DescribeModel(const ModelCodeInfo& info, const std::string& kind,
                                       bool discrete, int ensemble_size,
                                       const std::vector<std::string>& names, int nx, int nu);
// "a, b, c": names[from .. to − 1].
std::string NameList(const std::vector<std::string>& names, int from, int to);

// The NumPy module's argument check, shared by f and jacobian.
std::string PythonRows(int nx, int nu);

// ---- LaTeX ----

std::string LatexName(const std::string& name);
// One product of a sum: its sign (" + ", " - ", or "-" first), coefficient to 6 significant
// digits and factors; unit: a ±1 before factors is left out (exact kinematics).
std::string LatexProduct(const Product& p, const std::vector<std::string>& names, bool discrete,
                         bool first, bool unit = false);
// A sum; "0" when empty.
std::string LatexSum(const Sum& sum, const std::vector<std::string>& names, bool discrete,
                     bool unit = false);

}  // namespace sindyrl::code
