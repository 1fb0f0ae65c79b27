#pragma once
// Request bodies: JSON text → nlohmann::json, with errors a client can act on.

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace sindyrl {

// The body is not JSON (the contract's invalid_json).
class InvalidJson : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr int kMaxJsonDepth = 64;

// Parses `body`. An empty (or all-whitespace) body is `{}` when empty_is_object, else
// InvalidJson. A NaN / Infinity literal or a number beyond double range throws
// Error(kInvalidArgument) naming the field ("transitions[2].x[0] is NaN; ..."), since the
// contract treats non-finite numbers as bad arguments; any other syntax error, and nesting
// deeper than kMaxJsonDepth, throws InvalidJson with the position. A NUL byte anywhere is
// InvalidJson (the parser would otherwise stop at it and ignore the rest).
nlohmann::json ParseJsonBody(const std::string& body, bool empty_is_object);

}  // namespace sindyrl
