#include "http_harness.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "app/router.hpp"
#include "http/request_parser.hpp"

namespace sindyrl_fuzz {
namespace {

using sindyrl::HttpRequest;
using sindyrl::RequestParser;
using Status = RequestParser::Status;

[[noreturn]] void Finding(const std::string& what) {
  std::fprintf(stderr, "\n==== sindyrl fuzz finding (HTTP parser) ====\n%s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

// One message's outcome, as text: equal texts mean equal outcomes.
std::string Describe(Status status, size_t consumed, const RequestParser& p) {
  std::string out = "status " + std::to_string(static_cast<int>(status)) + " consumed " +
                    std::to_string(consumed);
  if (status == Status::kError) {
    return out + " error " + std::to_string(p.error().status) + " " + p.error().message;
  }
  const HttpRequest& r = p.request();
  out += " " + r.method + " " + r.path + " ? " + r.raw_query + " 1." +
         std::to_string(r.minor_version) + " keep " + std::to_string(r.keep_alive) + " expect " +
         std::to_string(r.expect_continue) + " te " + std::to_string(r.transfer_encoding) +
         " length " + (r.content_length ? std::to_string(*r.content_length) : "-") + " body " +
         std::to_string(r.body.size());
  for (const auto& [k, v] : r.headers) out += "\n  " + k + ": " + v;
  for (const auto& [k, v] : r.query) out += "\n  query " + k + " = " + v;
  return out;
}

// Route matching reads only the path: the Api behind it is never called here.
sindyrl::Router& PathRouter() {
  static sindyrl::Router* router = new sindyrl::Router(nullptr, nullptr, nullptr);
  return *router;
}

// What the parser promises about a request it accepted.
void CheckRequest(HttpRequest r, bool complete) {
  const bool routed =
      std::find(std::begin(sindyrl::kRoutedMethods), std::end(sindyrl::kRoutedMethods), r.method) !=
      std::end(sindyrl::kRoutedMethods);
  if (!routed) Finding("a method that is not routed was accepted: " + r.method);
  if (r.path.empty() || r.path[0] != '/') Finding("a path not starting with '/': " + r.path);
  for (const char c : r.path + r.raw_query) {
    if (c < 0x21 || c > 0x7e || c == '#') Finding("a path byte outside printable ASCII");
  }
  if (r.minor_version != 0 && r.minor_version != 1) Finding("a version other than 1.0 or 1.1");
  if (r.content_length && r.transfer_encoding) Finding("both Content-Length and TE accepted");
  if (complete && r.body.size() != r.content_length.value_or(0)) {
    Finding("a body of " + std::to_string(r.body.size()) + " bytes for Content-Length " +
            (r.content_length ? std::to_string(*r.content_length) : "none"));
  }
  for (const auto& [name, value] : r.headers) {
    if (name.empty()) Finding("an empty field name");
    for (const char c : name) {
      if (c >= 'A' && c <= 'Z') Finding("a field name not lowercased: " + name);
    }
    for (const char c : value) {
      if (c == '\r' || c == '\n' || c == '\0') Finding("CR, LF or NUL in a field value");
    }
  }
  PathRouter().Match(r);
  if (r.route >= 0 && PathRouter().RouteName(r.route).find("{id}") != std::string::npos &&
      PathRouter().SessionId(r).empty()) {
    Finding("a route with {id} matched without an id: " + r.path);
  }
}

// Parses `input` as pipelined messages in pieces of `piece` bytes; one line per message.
std::vector<std::string> ParseAll(std::string_view input, size_t piece) {
  std::vector<std::string> outcomes;
  RequestParser p;
  size_t pos = 0;
  for (int m = 0; m < kMaxMessages; ++m) {
    p.Reset();
    const size_t start = pos;
    Status s = Status::kNeedMore;
    bool body_read = false;
    while (true) {
      const size_t n = std::min(piece, input.size() - pos);
      size_t used = 0;
      s = p.Feed(input.substr(pos, n), &used);
      if (used > n) Finding("consumed more than it was given");
      pos += used;
      if (s == Status::kHeadComplete) {
        CheckRequest(p.request(), false);
        if (p.request().transfer_encoding) break;  // the daemon refuses it here (411)
        p.ReadBody();
        body_read = true;
        continue;
      }
      if (s == Status::kMessageComplete || s == Status::kError) break;
      if (used < n) Finding("need-more with bytes left unconsumed");
      if (pos >= input.size()) break;
    }
    if (s == Status::kMessageComplete) CheckRequest(p.request(), body_read);
    if (s == Status::kError) {
      const int st = p.error().status;
      if ((st != 400 && st != 414 && st != 431) || p.error().message.empty()) {
        Finding("error status " + std::to_string(st) + " '" + p.error().message + "'");
      }
    }
    outcomes.push_back(Describe(s, pos - start, p));
    if (s != Status::kMessageComplete) break;
  }
  return outcomes;
}

}  // namespace

void RunOneHttp(const uint8_t* data, size_t size) {
  if (size == 0) return;
  const size_t piece = data[0] % 13 + 1;
  const std::string_view input(reinterpret_cast<const char*>(data + 1), size - 1);
  const std::vector<std::string> whole = ParseAll(input, input.size() + 1);
  const std::vector<std::string> pieces = ParseAll(input, piece);
  if (whole != pieces) {
    std::string what = "in one piece and in pieces of " + std::to_string(piece) + " bytes differ:";
    for (size_t i = 0; i < std::max(whole.size(), pieces.size()); ++i) {
      what += "\n#" + std::to_string(i) + " whole:  " + (i < whole.size() ? whole[i] : "-");
      what += "\n#" + std::to_string(i) + " pieces: " + (i < pieces.size() ? pieces[i] : "-");
    }
    Finding(what);
  }
}

}  // namespace sindyrl_fuzz
