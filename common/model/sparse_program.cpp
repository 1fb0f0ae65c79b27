#include "model/sparse_program.hpp"

#include <map>
#include <utility>

#include "core/error.hpp"

namespace sindyrl {
namespace {

// A factor of the expanded product: the variable itself, or its sine or cosine.
enum class Atom : int { kVar, kSin, kCos };
using AtomKey = std::pair<Atom, int>;

class Builder {
 public:
  Builder(int nx, int nu) {
    p_.nx = nx;
    p_.nu = nu;
    p_.slots = nx + nu;
  }

  // The slot holding the product of a term's factors (the term must not be the constant).
  int TermSlot(const Term& term) {
    std::vector<AtomKey> atoms;
    for (const Factor& f : term.factors) {
      switch (f.kind) {
        case Factor::Kind::kPower:
          for (int k = 0; k < f.power; ++k) atoms.emplace_back(Atom::kVar, f.var);
          break;
        case Factor::Kind::kSin:
          atoms.emplace_back(Atom::kSin, f.var);
          break;
        case Factor::Kind::kCos:
          atoms.emplace_back(Atom::kCos, f.var);
          break;
      }
    }
    std::vector<AtomKey> prefix = {atoms[0]};
    int slot = AtomSlot(atoms[0]);
    for (size_t i = 1; i < atoms.size(); ++i) {
      prefix.push_back(atoms[i]);
      auto [it, inserted] = products_.emplace(prefix, p_.slots);
      if (inserted) {
        ++p_.slots;
        products_ops_.push_back({SparseProgram::Op::kMul, it->second, slot, AtomSlot(atoms[i])});
      }
      slot = it->second;
    }
    return slot;
  }

  SparseProgram Finish() {
    // Trigonometric atoms first (a sine and cosine of one variable as one op), then products;
    // products were created in prefix order, so each op's inputs come before it.
    for (const auto& [var, slots] : trig_) {
      const auto [s, c] = slots;
      if (s >= 0 && c >= 0) {
        p_.ops.push_back({SparseProgram::Op::kSinCos, s, var, c});
      } else if (s >= 0) {
        p_.ops.push_back({SparseProgram::Op::kSin, s, var, 0});
      } else {
        p_.ops.push_back({SparseProgram::Op::kCos, c, var, 0});
      }
    }
    p_.ops.insert(p_.ops.end(), products_ops_.begin(), products_ops_.end());
    return std::move(p_);
  }

  SparseProgram& program() { return p_; }

 private:
  int AtomSlot(const AtomKey& a) {
    if (a.first == Atom::kVar) return a.second;
    auto [it, inserted] = trig_.emplace(a.second, std::pair{-1, -1});
    int& slot = a.first == Atom::kSin ? it->second.first : it->second.second;
    if (slot < 0) slot = p_.slots++;
    return slot;
  }

  SparseProgram p_;
  std::map<std::vector<AtomKey>, int> products_;
  std::vector<SparseProgram::Op> products_ops_;
  std::map<int, std::pair<int, int>> trig_;  // variable → (sin slot, cos slot)
};

// outputs: nx, or nx + nv² for a mass-matrix program.
int Outputs(int nx, const std::vector<int32_t>& velocities) {
  const int nv = static_cast<int>(velocities.size());
  return nx + nv * nv;
}

void CheckShape(const FeatureLibrary& library, const Eigen::MatrixXd& c, int nx, int nu,
                const std::vector<int32_t>& velocities) {
  if (c.rows() != Outputs(nx, velocities) || c.cols() != library.size() ||
      library.num_variables() != nx + nu) {
    throw Error(ErrorCode::kInternal, "CompileSparseProgram: coefficients do not fit the library");
  }
  for (int32_t v : velocities) {
    if (v < 0 || v >= nx) throw Error(ErrorCode::kInternal, "CompileSparseProgram: a velocity");
  }
}

SparseProgram Compile(const FeatureLibrary& library, const Eigen::MatrixXd& coefficients, int nx,
                      int nu, const std::vector<int32_t>& velocities) {
  CheckShape(library, coefficients, nx, nu, velocities);
  const int outputs = Outputs(nx, velocities);
  Builder b(nx, nu);
  const std::vector<Term>& terms = library.terms();
  std::vector<int> slot(terms.size(), -2);  // −2: not needed yet
  for (int i = 0; i < outputs; ++i) {
    for (int j = 0; j < library.size(); ++j) {
      if (coefficients(i, j) != 0.0 && slot[static_cast<size_t>(j)] == -2) {
        const Term& t = terms[static_cast<size_t>(j)];
        slot[static_cast<size_t>(j)] = t.factors.empty() ? -1 : b.TermSlot(t);
      }
    }
  }
  SparseProgram& p = b.program();
  p.features = library.size();
  p.nv = static_cast<int>(velocities.size());
  p.velocities = velocities;
  for (int i = 0; i < outputs; ++i) {
    SparseProgram::Output out;
    out.begin = static_cast<int32_t>(p.nonzeros.size());
    for (int j = 0; j < library.size(); ++j) {
      const double c = coefficients(i, j);
      if (c == 0.0) continue;
      if (slot[static_cast<size_t>(j)] == -1) {
        out.bias += c;  // one constant term per library (duplicates are refused)
        out.bias_term = j;
      } else {
        p.nonzeros.push_back({slot[static_cast<size_t>(j)], j, c});
      }
    }
    out.count = static_cast<int32_t>(p.nonzeros.size()) - out.begin;
    p.outputs.push_back(out);
  }
  return b.Finish();
}

}  // namespace

SparseProgram CompileSparseProgram(const FeatureLibrary& library,
                                   const Eigen::MatrixXd& coefficients, int nx, int nu) {
  return Compile(library, coefficients, nx, nu, {});
}

SparseProgram CompileSolvedProgram(const FeatureLibrary& library,
                                   const Eigen::MatrixXd& coefficients, int nx, int nu,
                                   const std::vector<int32_t>& velocities) {
  return Compile(library, coefficients, nx, nu, velocities);
}

SparseProgram CompileUnionProgram(const FeatureLibrary& library,
                                  const std::vector<Eigen::MatrixXd>& members, int nx, int nu,
                                  const std::vector<int32_t>& velocities) {
  Eigen::MatrixXd any = Eigen::MatrixXd::Zero(Outputs(nx, velocities), library.size());
  for (const Eigen::MatrixXd& m : members) {
    CheckShape(library, m, nx, nu, velocities);
    any = (m.array() != 0.0).select(1.0, any);
  }
  SparseProgram p = Compile(library, any, nx, nu, velocities);
  for (SparseProgram::Output& o : p.outputs) o.bias = 0.0;
  for (SparseProgram::Nonzero& z : p.nonzeros) z.coef = 0.0;
  return p;
}

}  // namespace sindyrl
