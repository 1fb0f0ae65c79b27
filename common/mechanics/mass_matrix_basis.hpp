#pragma once
// The libraries of a mass-matrix model M(q)·ẇ = r(q, w, u) over a session's mechanics.
//
// φ(q), the trig basis of M's entries: 1, then every cos and sin of the angle coordinates, then
// their products of degree 2 in PySINDy's order (combinations with replacement of the
// variables c₁, s₁, c₂, s₂, ...), leaving out every sᵢ²: on the circle sᵢ² = 1 − cᵢ², and a
// basis that keeps both lets a fit write ẇᵢ = ẇᵢ·cᵢ² + ẇᵢ·sᵢ², so M_ii → 0. Linear coordinates
// never enter (M of a mechanical system depends on its angles only).
//
// ψ(q, w, u), r's library: φ(q) × {1, each action, each velocity, each product of two
// velocities}, multiplier-major (all of φ times 1, then all of φ times u₁, ...): a mechanical
// force is a trig function times one of those. The kinematic rows are in it too (ẋ = w is
// 1·w, (cos θ)' = −sin θ·w), so an nx × |ψ| matrix holds the whole right-hand side.
//
// Velocity row i regresses ẇᵢ on −ẇⱼ·φₖ for j ≠ i (its left-hand columns, (j, k) order) and
// on ψ: M_ii is fixed to 1.

#include <memory>
#include <string>
#include <vector>

#include "library/feature_library.hpp"
#include "mechanics/mechanics.hpp"

namespace sindyrl {

class MassMatrixBasis {
 public:
  // mechanics: valid for these names (Mechanics::Validate).
  MassMatrixBasis(Mechanics mechanics, std::vector<std::string> state_names,
                  std::vector<std::string> action_names);

  const Mechanics& mechanics() const { return mechanics_; }
  int state_dim() const { return static_cast<int>(state_names_.size()); }
  int action_dim() const { return static_cast<int>(action_names_.size()); }
  int nv() const { return mechanics_.size(); }
  const std::vector<std::string>& state_names() const { return state_names_; }
  const std::vector<std::string>& action_names() const { return action_names_; }
  // State index of velocity i.
  int velocity(int i) const { return mechanics_.velocities[static_cast<size_t>(i)]; }

  const FeatureLibrary& trig() const { return trig_; }    // φ over (x, u); "1" first
  const FeatureLibrary& force() const { return force_; }  // ψ over (x, u)
  int trig_size() const { return trig_.size(); }
  int force_size() const { return force_.size(); }
  // Columns of one velocity row's regression: K·(nv − 1) + |ψ|.
  int row_columns() const { return trig_size() * (nv() - 1) + force_size(); }
  // ψ's index of φₖ·wⱼ (the kinematic rows' terms).
  int force_index_velocity(int k, int j) const;
  // φ's index of cos and sin of angle coordinate i.
  int trig_cos(int coordinate) const;
  int trig_sin(int coordinate) const;

  // Left-hand term of ẇⱼ·φₖ: "(thdot)'" for φ₀ = 1, "cos_th (thdot)'" otherwise.
  std::string lhs_name(int j, int k) const;

  // The exact kinematic rows: ẋ of every coordinate state from the velocities, for rows of x.
  void Kinematics(const Eigen::MatrixXd& x, Eigen::MatrixXd* xdot) const;

 private:
  Mechanics mechanics_;
  std::vector<std::string> state_names_;
  std::vector<std::string> action_names_;
  std::vector<int> angle_slot_;  // per coordinate: its angle's number, −1 for a linear one
  FeatureLibrary trig_;
  FeatureLibrary force_;
};

using MassMatrixBasisPtr = std::shared_ptr<const MassMatrixBasis>;

}  // namespace sindyrl
