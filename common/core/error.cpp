#include "core/error.hpp"

namespace sindyrl {

const char* ErrorCodeName(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return "invalid_argument";
    case ErrorCode::kNotFound:
      return "not_found";
    case ErrorCode::kNotReady:
      return "not_ready";
    case ErrorCode::kNoSolution:
      return "no_solution";
    case ErrorCode::kResourceExhausted:
      return "resource_exhausted";
    case ErrorCode::kStorageUnavailable:
      return "storage_unavailable";
    case ErrorCode::kInternal:
      return "internal";
  }
  return "internal";
}

void ThrowInvalid(const std::string& message) { throw Error(ErrorCode::kInvalidArgument, message); }

FieldIssue FieldIssue::Under(std::string_view section) const {
  if (section.empty()) return *this;
  // An indexed field ("[2].x") joins without a dot.
  const bool index = !field.empty() && field[0] == '[';
  return {std::string(section) + (field.empty() || index ? "" : ".") + field, problem, show_value};
}

std::string IntegerRange(long long lo, long long hi) {
  return "must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi);
}

std::string IntegerAtLeast(long long lo) { return "must be an integer >= " + std::to_string(lo); }

}  // namespace sindyrl
