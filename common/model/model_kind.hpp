#pragma once
// What models the dynamics: STLSQ on a feature library (the study's SINDy), ridge least
// squares on the same library, or a feed-forward network.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/names.hpp"

namespace sindyrl {

// A new kind: its name here, its row in kModelKinds, its learner (learner/learner.cpp) and its
// JSON (server/codec/kind_codecs.hpp).
enum class ModelKind { kSindy, kLs, kNn };

struct ModelKindRow {
  ModelKind kind;
  bool sparse;  // Θ(x, u)·Ξᵀ over a feature library (model.library, model.optimizer apply)
};
inline constexpr ModelKindRow kModelKinds[] = {
    {ModelKind::kSindy, true}, {ModelKind::kLs, true}, {ModelKind::kNn, false}};

inline const char* ModelKindName(ModelKind kind) {
  switch (kind) {
    case ModelKind::kSindy:
      return "sindy";
    case ModelKind::kLs:
      return "ls";
    case ModelKind::kNn:
      return "nn";
  }
  return "sindy";
}

inline std::optional<ModelKind> ParseModelKind(std::string_view name) {
  for (const ModelKindRow& r : kModelKinds) {
    if (name == ModelKindName(r.kind)) return r.kind;
  }
  return std::nullopt;
}

// "sindy, ls or nn".
inline std::string ModelKindList() {
  std::vector<std::string> names;
  for (const ModelKindRow& r : kModelKinds) names.emplace_back(ModelKindName(r.kind));
  return JoinNames(names);
}

// The kinds whose model is Θ(x, u)·Ξᵀ over a feature library.
inline bool IsSparse(ModelKind kind) {
  for (const ModelKindRow& r : kModelKinds) {
    if (r.kind == kind) return r.sparse;
  }
  return false;
}

}  // namespace sindyrl
