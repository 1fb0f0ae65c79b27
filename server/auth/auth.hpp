#pragma once
// Bearer tokens → tenants. A token file has one "TOKEN TENANT" per line ('#' starts a comment,
// blank lines are skipped); a tenant may have several tokens (rotation). Tokens are secrets:
// nothing here puts one into an error message, and nothing logs them.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.hpp"

namespace sindyrl {

inline constexpr size_t kMinTokenLength = 16;
inline constexpr size_t kMaxTokenLength = 256;
inline constexpr size_t kMaxTenantLength = 64;

class Authenticator {
 public:
  // Parses the text of a token file; `source` names it in messages ("tokens.txt:3: ...").
  // Throws std::invalid_argument on the first bad line, a repeated token, or no tokens at all.
  static Authenticator Parse(const std::string& text, const std::string& source);
  // Reads and parses `path`; std::invalid_argument also when it cannot be read.
  static Authenticator Load(const std::string& path);

  // The tenant of an Authorization header value ("Bearer TOKEN"), or nullopt. The token is
  // compared with every configured token over the longest one's length, without an early
  // exit: the time depends on the number of tokens and that length, not on the candidate.
  std::optional<std::string> Authenticate(std::string_view authorization) const;

  size_t size() const { return entries_.size(); }
  // Distinct tenants, sorted.
  std::vector<std::string> tenants() const;
  // Non-empty when the file was readable by group or others (a warning for the log).
  const std::string& warning() const { return warning_; }

 private:
  struct Entry {
    std::string token;  // padded with NULs to max_length_ for the comparison
    size_t length = 0;
    std::string tenant;
  };
  std::vector<Entry> entries_;
  size_t max_length_ = 0;
  std::string warning_;
};

// Nothing when `name` is a valid tenant name, else why not (field "": the issue is the name's
// as a whole, and its Sentence() quotes the name where it helps).
Issue ValidateTenantName(const std::string& name);

}  // namespace sindyrl
