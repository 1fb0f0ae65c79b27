// The strict HTTP/1.1 request parser (server/http/request_parser.hpp): what it accepts, in
// pieces of any size, and every framing error it refuses with its status and message.

#include "http/request_parser.hpp"

#include <catch2/catch.hpp>
#include <string>
#include <vector>

using sindyrl::HttpRequest;
using sindyrl::ParserLimits;
using sindyrl::RequestParser;
using Status = sindyrl::RequestParser::Status;

namespace {

struct Outcome {
  Status status = Status::kNeedMore;
  size_t consumed = 0;  // of the whole input, up to the end of the message (or the error)
  int error_status = 0;
  std::string message;
};

// Feeds `input` in pieces of `piece` bytes; reads the body when the head is complete.
Outcome Run(RequestParser& p, const std::string& input, size_t piece = 1 << 20) {
  Outcome o;
  size_t pos = 0;
  while (true) {
    const size_t n = std::min(piece, input.size() - pos);
    size_t used = 0;
    o.status = p.Feed(std::string_view(input).substr(pos, n), &used);
    pos += used;
    if (o.status == Status::kHeadComplete) {
      p.ReadBody();
      continue;
    }
    if (o.status == Status::kMessageComplete || o.status == Status::kError) break;
    if (pos >= input.size()) break;
  }
  o.consumed = pos;
  o.error_status = p.error().status;
  o.message = p.error().message;
  return o;
}

Outcome Run(const std::string& input, size_t piece = 1 << 20, ParserLimits limits = {}) {
  RequestParser p(limits);
  return Run(p, input, piece);
}

}  // namespace

TEST_CASE(
    "a request parses into method and path and query and fields and body in pieces of any size",
    "[http][parser]") {
  const size_t piece = GENERATE(1, 2, 3, 7, 64, 1 << 20);
  CAPTURE(piece);
  const std::string text =
      "POST /v1/sessions/ab%2Fc/act?limit=5&x=a%20b+c&flag HTTP/1.1\r\n"
      "Host: example\r\n"
      "Content-Type:application/json \r\n"
      "X-Empty:\r\n"
      "Content-Length: 11\r\n"
      "\r\n"
      "{\"x\": [1]}\n";
  RequestParser p;
  const Outcome o = Run(p, text, piece);
  REQUIRE(o.status == Status::kMessageComplete);
  CHECK(o.consumed == text.size());
  const HttpRequest& r = p.request();
  CHECK(r.method == "POST");
  CHECK(r.path == "/v1/sessions/ab%2Fc/act");  // decoded per segment by the router
  CHECK(r.raw_query == "limit=5&x=a%20b+c&flag");
  CHECK(r.query.size() == 3);
  CHECK(r.query.find("limit")->second == "5");
  CHECK(r.query.find("x")->second == "a b c");
  CHECK(r.query.find("flag")->second.empty());
  CHECK(r.minor_version == 1);
  CHECK(r.headers.size() == 4);
  CHECK(r.Header("content-type") == "application/json");  // OWS trimmed, name lowercased
  CHECK(r.Header("x-empty") == "");
  CHECK(!r.Header("authorization"));
  CHECK(r.content_length == 11u);
  CHECK(r.body == "{\"x\": [1]}\n");
  CHECK(r.keep_alive);
  CHECK(!r.transfer_encoding);
}

TEST_CASE("pipelined requests: the parser stops at the end of the first", "[http][parser]") {
  const std::string first = "POST /a HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\n\r\nabc";
  const std::string second = "GET /b HTTP/1.1\r\nHost: x\r\n\r\n";
  RequestParser p;
  Outcome o = Run(p, first + second);
  REQUIRE(o.status == Status::kMessageComplete);
  CHECK(o.consumed == first.size());
  CHECK(p.request().body == "abc");
  p.Reset();
  o = Run(p, second);
  REQUIRE(o.status == Status::kMessageComplete);
  CHECK(p.request().path == "/b");
  CHECK(p.request().body.empty());
  CHECK(!p.request().content_length);
}

TEST_CASE("HTTP/1.0 and Connection and Expect set keep-alive and 100-continue", "[http][parser]") {
  RequestParser p;
  REQUIRE(Run(p, "GET / HTTP/1.0\r\n\r\n").status == Status::kMessageComplete);
  CHECK(p.request().minor_version == 0);  // no Host needed
  CHECK(!p.request().keep_alive);
  p.Reset();
  REQUIRE(Run(p, "GET / HTTP/1.0\r\nConnection: Keep-Alive\r\n\r\n").status ==
          Status::kMessageComplete);
  CHECK(p.request().keep_alive);
  p.Reset();
  REQUIRE(Run(p, "GET / HTTP/1.1\r\nHost: x\r\nConnection: TE, close\r\n\r\n").status ==
          Status::kMessageComplete);
  CHECK(!p.request().keep_alive);
  p.Reset();
  REQUIRE(Run(p, "POST / HTTP/1.1\r\nHost: x\r\nExpect: 100-continue\r\nContent-Length: 1\r\n\r\nx")
              .status == Status::kMessageComplete);
  CHECK(p.request().expect_continue);
}

TEST_CASE("up to four empty lines before the request line are skipped", "[http][parser]") {
  CHECK(Run("\r\n\r\nGET / HTTP/1.1\r\nHost: x\r\n\r\n").status == Status::kMessageComplete);
  CHECK(Run("\r\n\r\n\r\n\r\nGET / HTTP/1.1\r\nHost: x\r\n\r\n").status ==
        Status::kMessageComplete);
  const Outcome o = Run("\r\n\r\n\r\n\r\n\r\nGET / HTTP/1.1\r\nHost: x\r\n\r\n");
  CHECK(o.status == Status::kError);
  CHECK(o.message.find("empty lines") != std::string::npos);
}

TEST_CASE("Transfer-Encoding alone is framed for the caller to refuse and a huge length saturates",
          "[http][parser]") {
  RequestParser p;
  size_t used = 0;
  const std::string te = "POST / HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n5\r\n";
  CHECK(p.Feed(te, &used) == Status::kHeadComplete);
  CHECK(te.substr(used) == "5\r\n");
  CHECK(p.request().transfer_encoding);
  CHECK(!p.request().content_length);
  p.Reset();
  CHECK(p.Feed("POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999999999999999999\r\n\r\n",
               &used) == Status::kHeadComplete);
  CHECK(p.request().content_length == UINT64_MAX);
  p.Reset();
  CHECK(p.Feed("POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 007\r\n\r\n", &used) ==
        Status::kHeadComplete);
  CHECK(p.request().content_length == 7u);
}

TEST_CASE("framing errors are refused with their status and a message naming what was wrong",
          "[http][parser]") {
  struct Case {
    const char* what;
    std::string input;
    int status;
    const char* message;
  };
  const std::string h = "Host: x\r\n";
  const std::vector<Case> cases = {
      // Methods.
      {"unknown method", "BREW / HTTP/1.1\r\n" + h + "\r\n", 400, "the method 'BREW' is not one"},
      {"lowercase method", "get / HTTP/1.1\r\n" + h + "\r\n", 400, "case-sensitive"},
      {"TRACE", "TRACE / HTTP/1.1\r\n" + h + "\r\n", 400, "'TRACE'"},
      {"CONNECT", "CONNECT x:443 HTTP/1.1\r\n" + h + "\r\n", 400, "'CONNECT'"},
      {"a long method", std::string(40, 'A') + " / HTTP/1.1\r\n\r\n", 400, "does not start with"},
      {"TLS", std::string("\x16\x03\x01\x02\x00", 5), 400, "TLS"},
      {"a bare LF first", "\nGET / HTTP/1.1\r\n" + h + "\r\n", 400, "bare LF"},
      // Targets.
      {"two spaces", "GET  / HTTP/1.1\r\n" + h + "\r\n", 400, "single spaces"},
      {"absolute-form", "GET http://x/ HTTP/1.1\r\n" + h + "\r\n", 400, "origin-form"},
      {"asterisk-form", "OPTIONS * HTTP/1.1\r\n" + h + "\r\n", 400, "asterisk-form"},
      {"a control byte", "GET /a\x01 HTTP/1.1\r\n" + h + "\r\n", 400, "the byte %01"},
      {"a byte over 0x7e", "GET /\xc3\xa9 HTTP/1.1\r\n" + h + "\r\n", 400, "the byte %C3"},
      {"a fragment", "GET /a#b HTTP/1.1\r\n" + h + "\r\n", 400, "fragment"},
      {"a bad escape", "GET /a%2x HTTP/1.1\r\n" + h + "\r\n", 400, "two hex digits"},
      {"an escape cut", "GET /a% HTTP/1.1\r\n" + h + "\r\n", 400, "two hex digits"},
      {"a long target", "GET /" + std::string(9000, 'a') + " HTTP/1.1\r\n" + h + "\r\n", 414,
       "longer than 8192 bytes"},
      // Versions.
      {"HTTP/9.9", "GET / HTTP/9.9\r\n" + h + "\r\n", 400, "'HTTP/9.9' is not HTTP/1.0 or"},
      {"HTTP/1.2", "GET / HTTP/1.2\r\n" + h + "\r\n", 400, "'HTTP/1.2'"},
      {"HTTP/2.0", "GET / HTTP/2.0\r\n" + h + "\r\n", 400, "'HTTP/2.0'"},
      {"lowercase version", "GET / http/1.1\r\n" + h + "\r\n", 400, "'http/1.1'"},
      {"a long version", "GET / HTTP/1.1.1\r\n" + h + "\r\n", 400, "is not HTTP/1.0"},
      {"HTTP/0.9", "GET /\r\n\r\n", 400, "no HTTP version"},
      {"a fourth part", "GET / HTTP/1.1 x\r\n" + h + "\r\n", 400, "more than three parts"},
      {"a bare LF after the request line", "GET / HTTP/1.1\n" + h + "\r\n", 400, "bare LF"},
      {"a bare CR in the request line", "GET / HTTP/1.1\rHost: x\r\n\r\n", 400, "bare CR"},
      // Field lines.
      {"obs-fold", "GET / HTTP/1.1\r\n" + h + "X-A: a\r\n b\r\n\r\n", 400, "line folding"},
      {"whitespace before the first field", "GET / HTTP/1.1\r\n " + h + "\r\n", 400,
       "between the request line and the first header"},
      {"space before the colon", "GET / HTTP/1.1\r\n" + h + "Content-Length : 0\r\n\r\n", 400,
       "whitespace between the header field name 'Content-Length' and the colon"},
      {"tab before the colon", "GET / HTTP/1.1\r\nHost\t: x\r\n\r\n", 400, "'Host' and the colon"},
      {"an empty field name", "GET / HTTP/1.1\r\n" + h + ": x\r\n\r\n", 400, "empty field name"},
      {"no colon", "GET / HTTP/1.1\r\n" + h + "X-A\r\n\r\n", 400, "'X-A' has no colon"},
      {"an invalid name byte", "GET / HTTP/1.1\r\n" + h + "X(A): b\r\n\r\n", 400,
       "'X(' holds an invalid character"},
      {"an invalid first name byte", "GET / HTTP/1.1\r\n" + h + "\x7f: b\r\n\r\n", 400,
       "starts with an invalid character"},
      {"a NUL in a value", "GET / HTTP/1.1\r\n" + h + "X-A: a" + '\0' + "b\r\n\r\n", 400,
       "'X-A' holds a control byte"},
      {"a bare CR in a value", "GET / HTTP/1.1\r\n" + h + "X-A: a\rb\r\n\r\n", 400, "bare CR"},
      {"a bare LF ends a field", "GET / HTTP/1.1\r\n" + h + "X-A: a\n\r\n", 400,
       "bare LF ends the header field 'X-A'"},
      {"a bare LF ends the head", "GET / HTTP/1.1\r\n" + h + "\n", 400, "bare LF"},
      {"a bare CR ends the head", "GET / HTTP/1.1\r\n" + h + "\rX", 400, "bare CR"},
      // Framing.
      {"CL.CL, different",
       "POST / HTTP/1.1\r\n" + h + "Content-Length: 5\r\nContent-Length: 6\r\n\r\n", 400,
       "two Content-Length fields"},
      {"CL.CL, equal", "POST / HTTP/1.1\r\n" + h + "Content-Length: 5\r\ncontent-length: 5\r\n\r\n",
       400, "two Content-Length fields"},
      {"CL.TE",
       "POST / HTTP/1.1\r\n" + h + "Content-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n", 400,
       "both Content-Length and Transfer-Encoding"},
      {"TE.CL",
       "POST / HTTP/1.1\r\n" + h + "Transfer-Encoding: chunked\r\nContent-Length: 5\r\n\r\n", 400,
       "both Transfer-Encoding and Content-Length"},
      {"a non-numeric length", "POST / HTTP/1.1\r\n" + h + "Content-Length: abc\r\n\r\n", 400,
       "Content-Length 'abc' is not a byte count"},
      {"a negative length", "POST / HTTP/1.1\r\n" + h + "Content-Length: -1\r\n\r\n", 400,
       "'-1' is not a byte count"},
      {"a signed length", "POST / HTTP/1.1\r\n" + h + "Content-Length: +1\r\n\r\n", 400,
       "'+1' is not"},
      {"a length list", "POST / HTTP/1.1\r\n" + h + "Content-Length: 5, 5\r\n\r\n", 400,
       "'5, 5' is not"},
      {"an empty length", "POST / HTTP/1.1\r\n" + h + "Content-Length:\r\n\r\n", 400,
       "'' is not a byte count"},
      {"no Host", "GET / HTTP/1.1\r\n\r\n", 400, "must have a Host field"},
      {"two Hosts", "GET / HTTP/1.1\r\n" + h + h + "\r\n", 400, "two Host fields"},
      // Sizes.
      {"a large header section",
       "GET / HTTP/1.1\r\n" + h + "X-Big: " + std::string(20000, 'a') + "\r\n\r\n", 431,
       "larger than 16384 bytes"},
  };
  for (const Case& c : cases) {
    const size_t piece = GENERATE(1, 1 << 20);
    CAPTURE(c.what, piece);
    const Outcome o = Run(c.input, piece);
    CHECK(o.status == Status::kError);
    CHECK(o.error_status == c.status);
    INFO(o.message);
    CHECK(o.message.find(c.message) != std::string::npos);
  }
}

TEST_CASE("more header fields than the limit are 431 and an error is final", "[http][parser]") {
  std::string flood = "GET / HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 200; ++i) flood += "X-Flood: y\r\n";
  RequestParser p;
  const Outcome o = Run(p, flood + "\r\n");
  CHECK(o.status == Status::kError);
  CHECK(o.error_status == 431);
  CHECK(o.message == "the request has more than 100 header fields");
  // Further bytes change nothing.
  size_t used = 1;
  CHECK(p.Feed("GET / HTTP/1.1\r\nHost: x\r\n\r\n", &used) == Status::kError);
  CHECK(used == 0);
  // The limits are options.
  ParserLimits small;
  small.max_headers = 2;
  small.max_target_bytes = 4;
  CHECK(Run("GET / HTTP/1.1\r\nHost: x\r\nA: 1\r\n\r\n", 1, small).status ==
        Status::kMessageComplete);
  CHECK(Run("GET / HTTP/1.1\r\nHost: x\r\nA: 1\r\nB: 2\r\n\r\n", 1, small).error_status == 431);
  CHECK(Run("GET /abc HTTP/1.1\r\nHost: x\r\n\r\n", 1, small).status == Status::kMessageComplete);
  CHECK(Run("GET /abcd HTTP/1.1\r\nHost: x\r\n\r\n", 1, small).error_status == 414);
}

TEST_CASE("the error is found at the first byte that makes the request invalid", "[http][parser]") {
  // A smuggled request after a bad one is never reached: the parser stops at the method.
  const std::string hidden = "POST /v1/sessions HTTP/1.1\r\nHost: x\r\n\r\n";
  const Outcome o = Run("BREW /v1/sessions HTTP/1.1\r\nHost: x\r\n\r\n" + hidden);
  CHECK(o.status == Status::kError);
  CHECK(o.consumed == 5);  // "BREW "
  // A URI over the limit is refused as soon as it is over, not at its end.
  ParserLimits small;
  small.max_target_bytes = 10;
  const Outcome u = Run("GET /" + std::string(1000, 'a'), 1 << 20, small);
  CHECK(u.error_status == 414);
  CHECK(u.consumed == 4 + 10 + 1);
}
