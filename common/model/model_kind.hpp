#pragma once
// What models the dynamics: STLSQ on a feature library (the study's SINDy), ridge least
// squares on the same library, or a feed-forward network.

#include <optional>
#include <string_view>

namespace sindyrl {

enum class ModelKind { kSindy, kLs, kNn };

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
  for (ModelKind k : {ModelKind::kSindy, ModelKind::kLs, ModelKind::kNn}) {
    if (name == ModelKindName(k)) return k;
  }
  return std::nullopt;
}

// The kinds whose model is Θ(x, u)·Ξᵀ over a feature library.
inline bool IsSparse(ModelKind kind) { return kind != ModelKind::kNn; }

}  // namespace sindyrl
