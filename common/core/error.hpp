#pragma once
// Typed errors of the core. The HTTP layer maps each code once to a status and the
// contract's {"error": {"code", "message"}} body; the core never speaks HTTP.

#include <stdexcept>
#include <string>

namespace sindyrl {

enum class ErrorCode {
  kInvalidArgument,    // 400 invalid_argument
  kNotFound,           // 404 not_found
  kNotReady,           // 409 not_ready
  kResourceExhausted,  // 429 resource_exhausted
  kInternal,           // 500 internal
};

// Contract name of a code ("invalid_argument", ...).
const char* ErrorCodeName(ErrorCode code);

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ErrorCode code() const { return code_; }

 private:
  ErrorCode code_;
};

// Throws Error(kInvalidArgument, message).
[[noreturn]] void ThrowInvalid(const std::string& message);

}  // namespace sindyrl
