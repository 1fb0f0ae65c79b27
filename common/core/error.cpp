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

std::string ShownText(std::string_view text, size_t max, Notation notation) {
  constexpr const char* kHex = "0123456789ABCDEF";
  std::string out;
  size_t whole = 0;  // out's length after the last piece that leaves room for "..."
  for (size_t i = 0; i < text.size(); ++i) {
    const auto u = static_cast<unsigned char>(text[i]);
    const bool printable = u >= 0x20 && u < 0x7f;
    if (printable || (notation == Notation::kJson && u >= 0x80)) {
      out.push_back(text[i]);
    } else if (notation == Notation::kPercent) {
      out.append({'%', kHex[u >> 4], kHex[u & 15]});
    } else {
      out.append({'\\', 'u', '0', '0', kHex[u >> 4], kHex[u & 15]});
    }
    // A UTF-8 character is not split: its continuation bytes stay with it.
    const bool continues = notation == Notation::kJson && i + 1 < text.size() &&
                           (static_cast<unsigned char>(text[i + 1]) & 0xC0) == 0x80;
    if (!continues && out.size() + 3 <= max) whole = out.size();
    if (out.size() > max) {
      out.resize(whole);
      return out + "...";
    }
  }
  return out;
}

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
