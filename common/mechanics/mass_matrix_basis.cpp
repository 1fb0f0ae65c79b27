#include "mechanics/mass_matrix_basis.hpp"

namespace sindyrl {
namespace {

std::string Product(const std::string& a, const std::string& b) {
  if (a == "1") return b;
  if (b == "1") return a;
  return a + "*" + b;
}

// φ's terms over the angles' (cos, sin) state names, in PySINDy's degree-≤2 order without sᵢ².
std::vector<std::string> TrigTerms(const std::vector<std::string>& trig_vars) {
  std::vector<std::string> terms{"1"};
  const size_t n = trig_vars.size();
  for (const std::string& v : trig_vars) terms.push_back(v);
  for (size_t p = 0; p < n; ++p) {
    for (size_t q = p; q < n; ++q) {
      if (p == q && p % 2 == 1) continue;  // sᵢ²: the identity's redundant term
      terms.push_back(p == q ? trig_vars[p] + "^2" : trig_vars[p] + "*" + trig_vars[q]);
    }
  }
  return terms;
}

FeatureLibrary TermLibrary(const std::vector<std::string>& terms,
                           const std::vector<std::string>& variables) {
  LibraryOptions o;
  o.terms = terms;
  o.angle_identities = AngleIdentities::kKeep;  // the terms are reduced already
  return FeatureLibrary(o, variables);
}

}  // namespace

MassMatrixBasis::MassMatrixBasis(Mechanics mechanics, std::vector<std::string> state_names,
                                 std::vector<std::string> action_names)
    : mechanics_(std::move(mechanics)),
      state_names_(std::move(state_names)),
      action_names_(std::move(action_names)) {
  std::vector<std::string> variables = state_names_;
  variables.insert(variables.end(), action_names_.begin(), action_names_.end());
  std::vector<std::string> trig_vars;
  for (const Coordinate& c : mechanics_.coordinates) {
    angle_slot_.push_back(c.angle ? static_cast<int>(trig_vars.size() / 2) : -1);
    if (!c.angle) continue;
    trig_vars.push_back(state_names_[static_cast<size_t>(c.angle->cos_index)]);
    trig_vars.push_back(state_names_[static_cast<size_t>(c.angle->sin_index)]);
  }
  const std::vector<std::string> phi = TrigTerms(trig_vars);
  std::vector<std::string> multipliers{"1"};
  for (const std::string& a : action_names_) multipliers.push_back(a);
  for (int j = 0; j < nv(); ++j)
    multipliers.push_back(state_names_[static_cast<size_t>(velocity(j))]);
  for (int j = 0; j < nv(); ++j) {
    const std::string& wj = state_names_[static_cast<size_t>(velocity(j))];
    multipliers.push_back(wj + "^2");
    for (int l = j + 1; l < nv(); ++l) {
      multipliers.push_back(wj + "*" + state_names_[static_cast<size_t>(velocity(l))]);
    }
  }
  std::vector<std::string> psi;
  for (const std::string& m : multipliers) {
    for (const std::string& f : phi) psi.push_back(Product(f, m));
  }
  trig_ = TermLibrary(phi, variables);
  force_ = TermLibrary(psi, variables);
}

int MassMatrixBasis::force_index_velocity(int k, int j) const {
  return (1 + action_dim() + j) * trig_size() + k;
}

int MassMatrixBasis::trig_cos(int coordinate) const {
  return 1 + 2 * angle_slot_[static_cast<size_t>(coordinate)];
}

int MassMatrixBasis::trig_sin(int coordinate) const { return trig_cos(coordinate) + 1; }

std::string MassMatrixBasis::lhs_name(int j, int k) const {
  const std::string d = "(" + state_names_[static_cast<size_t>(velocity(j))] + ")'";
  return k == 0 ? d : trig_.terms()[static_cast<size_t>(k)].name + " " + d;
}

void MassMatrixBasis::Kinematics(const Eigen::MatrixXd& x, Eigen::MatrixXd* xdot) const {
  for (int i = 0; i < nv(); ++i) {
    const Coordinate& c = mechanics_.coordinates[static_cast<size_t>(i)];
    const auto w = x.col(velocity(i));
    if (!c.angle) {
      xdot->col(c.index) = w;
      continue;
    }
    const int ci = c.angle->cos_index, si = c.angle->sin_index;
    xdot->col(ci) = -(x.col(si).array() * w.array()).matrix();
    xdot->col(si) = (x.col(ci).array() * w.array()).matrix();
  }
}

}  // namespace sindyrl
