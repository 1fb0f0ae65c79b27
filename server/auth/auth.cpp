#include "auth/auth.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "registry/session_registry.hpp"

namespace sindyrl {
namespace {

bool TokenChar(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' ||
         c == '_' || c == '~' || c == '+' || c == '/' || c == '=' || c == '-';
}

bool TenantChar(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '.' || c == '-';
}

bool Space(char c) { return c == ' ' || c == '\t'; }

std::vector<std::string> Fields(const std::string& line) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && Space(line[i])) ++i;
    if (i >= line.size() || line[i] == '#') break;  // the rest is a comment
    size_t j = i;
    while (j < line.size() && !Space(line[j])) ++j;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

// What is wrong with a token, without quoting it.
std::string TokenProblem(const std::string& token) {
  if (token.size() < kMinTokenLength) {
    return "the token has " + std::to_string(token.size()) + " characters; at least " +
           std::to_string(kMinTokenLength) + " are required";
  }
  if (token.size() > kMaxTokenLength) {
    return "the token has " + std::to_string(token.size()) + " characters; at most " +
           std::to_string(kMaxTokenLength) + " are allowed";
  }
  for (size_t i = 0; i < token.size(); ++i) {
    if (!TokenChar(token[i])) {
      return "the token's character " + std::to_string(i + 1) +
             " is not one of A-Z a-z 0-9 . _ ~ + / = -";
    }
  }
  return {};
}

// Stops the optimiser from turning the comparison loops into an early exit.
inline void Opaque(unsigned& v) { asm volatile("" : "+r"(v)); }

}  // namespace

Issue ValidateTenantName(const std::string& name) {
  const auto issue = [](std::string sentence) {
    return FieldIssue{"", std::move(sentence), false};
  };
  if (name.empty()) return issue("the tenant name is empty");
  if (name.size() > kMaxTenantLength) {
    return issue("the tenant name has " + std::to_string(name.size()) + " characters; at most " +
                 std::to_string(kMaxTenantLength) + " are allowed");
  }
  for (const char c : name) {
    if (!TenantChar(c))
      return issue("the tenant name '" + name + "' may hold only A-Z a-z 0-9 _ . -");
  }
  if (name == kAnonymousTenant) {
    return issue(std::string("the tenant name '") + kAnonymousTenant +
                 "' is reserved for a daemon without --tokens");
  }
  return std::nullopt;
}

Authenticator Authenticator::Parse(const std::string& text, const std::string& source) {
  Authenticator auth;
  std::map<std::string, size_t> seen;  // token → line
  std::istringstream in(text);
  std::string line;
  size_t number = 0;
  const auto fail = [&](const std::string& why) {
    throw std::invalid_argument(source + ":" + std::to_string(number) + ": " + why);
  };
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::vector<std::string> fields = Fields(line);
    if (fields.empty()) continue;
    if (fields.size() != 2) {
      fail("expected TOKEN TENANT, got " + std::to_string(fields.size()) + " field" +
           (fields.size() == 1 ? "" : "s"));
    }
    if (const std::string p = TokenProblem(fields[0]); !p.empty()) fail(p);
    if (const Issue issue = ValidateTenantName(fields[1])) fail(issue->Sentence());
    const auto [it, inserted] = seen.emplace(fields[0], number);
    if (!inserted) fail("repeats the token of line " + std::to_string(it->second));
    auth.entries_.push_back(Entry{fields[0], fields[0].size(), fields[1]});
    auth.max_length_ = std::max(auth.max_length_, fields[0].size());
  }
  if (auth.entries_.empty()) {
    throw std::invalid_argument(source + ": holds no tokens (lines of TOKEN TENANT)");
  }
  for (Entry& e : auth.entries_) e.token.resize(auth.max_length_, '\0');
  return auth;
}

Authenticator Authenticator::Load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("cannot read the token file " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw std::invalid_argument("cannot read the token file " + path);
  Authenticator auth = Parse(ss.str(), path);
  struct stat st {};
  if (stat(path.c_str(), &st) == 0 && (st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    auth.warning_ = "the token file " + path +
                    " is readable by group or others; chmod 600 it (it holds secrets)";
  }
  return auth;
}

std::optional<std::string> Authenticator::Authenticate(std::string_view header) const {
  // "Bearer" (any case), one or more spaces, the token; surrounding whitespace is ignored.
  while (!header.empty() && Space(header.front())) header.remove_prefix(1);
  while (!header.empty() && Space(header.back())) header.remove_suffix(1);
  constexpr std::string_view kScheme = "bearer";
  if (header.size() <= kScheme.size()) return std::nullopt;
  for (size_t i = 0; i < kScheme.size(); ++i) {
    const char c = header[i];
    if ((c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c) != kScheme[i]) return std::nullopt;
  }
  if (!Space(header[kScheme.size()])) return std::nullopt;
  std::string_view candidate = header.substr(kScheme.size());
  while (!candidate.empty() && Space(candidate.front())) candidate.remove_prefix(1);

  // Branches below depend only on the candidate's length (the client knows it) and on the
  // configured count and longest length, never on a token's bytes or length.
  unsigned found = 0;
  size_t index = 0;
  for (size_t k = 0; k < entries_.size(); ++k) {
    const Entry& e = entries_[k];
    unsigned diff = static_cast<unsigned>((candidate.size() ^ e.length) != 0);
    for (size_t i = 0; i < max_length_; ++i) {
      const unsigned char a = i < candidate.size() ? static_cast<unsigned char>(candidate[i]) : 0;
      diff |= a ^ static_cast<unsigned char>(e.token[i]);
      Opaque(diff);
    }
    const unsigned match = 1u ^ ((diff | (0u - diff)) >> 31);  // 1 when diff == 0
    const size_t mask = 0 - static_cast<size_t>(match);
    index = (index & ~mask) | (k & mask);
    found |= match;
  }
  if (!found || candidate.size() > max_length_) return std::nullopt;
  return entries_[index].tenant;
}

std::vector<std::string> Authenticator::tenants() const {
  std::set<std::string> names;
  for (const Entry& e : entries_) names.insert(e.tenant);
  return {names.begin(), names.end()};
}

}  // namespace sindyrl
