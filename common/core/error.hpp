#pragma once
// Typed errors of the core. The HTTP layer maps each code once to a status and the
// contract's {"error": {"code", "message"}} body; the core never speaks HTTP.

#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace sindyrl {

enum class ErrorCode {
  kInvalidArgument,     // 400 invalid_argument
  kNotFound,            // 404 not_found
  kNotReady,            // 409 not_ready
  kNoSolution,          // 422 no_solution: well formed, but the problem has no solution here
  kResourceExhausted,   // 429 resource_exhausted
  kStorageUnavailable,  // 507 storage_unavailable: a write or sync of durable state failed
  kInternal,            // 500 internal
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

// A configuration field that is wrong, named by a neutral id relative to whoever checks it
// ("horizon", "hidden[2]"), with what is wrong ("must be an integer from 1 to 1000"). An
// options struct reports its own fields; the session configuration puts them in their section
// (Under("planner")); the server's codec turns the id into the request's JSON path and adds
// the value the client sent.
struct FieldIssue {
  std::string field;
  std::string problem;
  bool show_value = true;  // false when the problem already quotes the values it is about

  FieldIssue Under(std::string_view section) const;
  // "horizon must be ..." (the problem alone for the options as a whole, field "").
  std::string Sentence() const { return field.empty() ? problem : field + " " + problem; }
};
using Issue = std::optional<FieldIssue>;

// An Error(kInvalidArgument) that carries its FieldIssue, for configuration checks made where
// the configuration is used (a library term that does not parse, say).
class FieldError : public Error {
 public:
  explicit FieldError(FieldIssue issue)
      : Error(ErrorCode::kInvalidArgument, issue.Sentence()), issue_(std::move(issue)) {}
  const FieldIssue& issue() const { return issue_; }

 private:
  FieldIssue issue_;
};

// "must be an integer from lo to hi" / "must be an integer >= lo": the wording of every
// integer range.
std::string IntegerRange(long long lo, long long hi);
std::string IntegerAtLeast(long long lo);

}  // namespace sindyrl
