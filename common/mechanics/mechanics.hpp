#pragma once
// A mechanical system's coordinates and velocities, as a mass-matrix model (model.form
// "mass_matrix") reads its state: coordinate i is a linear state or a declared angle pair
// (cos, sin), velocity i is a state, the time derivative of coordinate i. Every state is a
// coordinate, part of one, or a velocity. Indices are states of the session.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/angle_pair.hpp"
#include "core/error.hpp"

namespace sindyrl {

// How a sparse model is written: ẋ = Θ(x, u)·Ξᵀ, or M(q)·ẇ = r(q, w, u) with exact kinematics.
enum class ModelForm { kExplicit, kMassMatrix };
const char* ModelFormName(ModelForm form);  // "explicit", "mass_matrix"
std::optional<ModelForm> ParseModelForm(std::string_view name);
inline constexpr ModelForm kModelForms[] = {ModelForm::kExplicit, ModelForm::kMassMatrix};
std::string ModelFormList();  // "explicit or mass_matrix"

struct Coordinate {
  int index = -1;                  // a linear coordinate's state (when angle is empty)
  std::optional<AnglePair> angle;  // an angle coordinate's pair
};

struct Mechanics {
  static constexpr size_t kMaxAngles = 4;  // the guard's grid has 16^angles points

  std::vector<Coordinate> coordinates;
  std::vector<int> velocities;  // velocities[i]: the state that is d(coordinates[i])/dt

  int size() const { return static_cast<int>(coordinates.size()); }
  bool empty() const { return coordinates.empty() && velocities.empty(); }
  // The angle coordinates' pairs, in coordinate order.
  std::vector<AnglePair> angle_pairs() const;
  // The first wrong field ("velocities[1]", "coordinates[0].cos"), or nothing: shapes, states
  // in range, pairs among `angles`, each state used once, every state used.
  Issue Validate(const std::vector<std::string>& state_names,
                 const std::vector<AnglePair>& angles) const;
};

}  // namespace sindyrl
