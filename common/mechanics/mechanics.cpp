#include "mechanics/mechanics.hpp"

#include <algorithm>

#include "core/names.hpp"

namespace sindyrl {
namespace {

std::string At(const char* field, size_t i) {
  return std::string(field) + "[" + std::to_string(i) + "]";
}

}  // namespace

const char* ModelFormName(ModelForm form) {
  switch (form) {
    case ModelForm::kExplicit:
      return "explicit";
    case ModelForm::kMassMatrix:
      return "mass_matrix";
  }
  return "explicit";
}

std::optional<ModelForm> ParseModelForm(std::string_view name) {
  for (ModelForm f : kModelForms) {
    if (name == ModelFormName(f)) return f;
  }
  return std::nullopt;
}

std::string ModelFormList() {
  std::vector<std::string> names;
  for (ModelForm f : kModelForms) names.emplace_back(ModelFormName(f));
  return JoinNames(names);
}

std::vector<AnglePair> Mechanics::angle_pairs() const {
  std::vector<AnglePair> pairs;
  for (const Coordinate& c : coordinates) {
    if (c.angle) pairs.push_back(*c.angle);
  }
  return pairs;
}

Issue Mechanics::Validate(const std::vector<std::string>& state_names,
                          const std::vector<AnglePair>& angles) const {
  const int nx = static_cast<int>(state_names.size());
  if (coordinates.empty()) return FieldIssue{"coordinates", "must hold at least one coordinate"};
  if (velocities.size() != coordinates.size()) {
    return FieldIssue{"velocities",
                      "has " + std::to_string(velocities.size()) + " names; coordinates has " +
                          std::to_string(coordinates.size()) +
                          " (velocities[i] is the time derivative of coordinates[i])",
                      false};
  }
  // Who uses each state, so a second use names both.
  std::vector<std::string> used(static_cast<size_t>(nx));
  auto use = [&](int s, const std::string& field) -> Issue {
    if (s < 0 || s >= nx) return FieldIssue{field, "names a state this session does not have"};
    std::string& who = used[static_cast<size_t>(s)];
    if (!who.empty()) {
      return FieldIssue{field,
                        "uses state " + state_names[static_cast<size_t>(s)] +
                            ", which is already " + who + "; each state is used once",
                        false};
    }
    who = field;
    return std::nullopt;
  };
  for (size_t i = 0; i < coordinates.size(); ++i) {
    const Coordinate& c = coordinates[i];
    const std::string f = At("coordinates", i);
    if (!c.angle) {
      if (Issue e = use(c.index, f)) return e;
      continue;
    }
    const AnglePair& p = *c.angle;
    const bool declared = std::any_of(angles.begin(), angles.end(), [&](const AnglePair& a) {
      return a.cos_index == p.cos_index && a.sin_index == p.sin_index;
    });
    if (!declared) {
      return FieldIssue{f, "is an angle pair that the session's angles do not declare", false};
    }
    if (Issue e = use(p.cos_index, f + ".cos")) return e;
    if (Issue e = use(p.sin_index, f + ".sin")) return e;
  }
  if (angle_pairs().size() > kMaxAngles) {
    return FieldIssue{"coordinates",
                      "holds " + std::to_string(angle_pairs().size()) +
                          " angle pairs; the det-M guard's grid (16 points per "
                          "angle) allows at most " +
                          std::to_string(kMaxAngles),
                      false};
  }
  for (size_t i = 0; i < velocities.size(); ++i) {
    if (Issue e = use(velocities[i], At("velocities", i))) return e;
  }
  for (int s = 0; s < nx; ++s) {
    if (used[static_cast<size_t>(s)].empty()) {
      return FieldIssue{"",
                        "leaves state " + state_names[static_cast<size_t>(s)] +
                            " out; every state must be a coordinate (or part of one) or a "
                            "velocity",
                        false};
    }
  }
  return std::nullopt;
}

}  // namespace sindyrl
