#pragma once
// A strict, incremental HTTP/1.1 request parser (RFC 9112), with no sockets in it: bytes go in
// as they arrive, in pieces of any size, and it says when the head is complete, when the
// message is, or what was wrong. It reads exactly one message and stops at its last byte, so
// whatever follows (a pipelined request) stays with the caller.
//
// Refused, each with 400 and a message naming what was wrong (414 for a long target, 431 for
// a large header section): an unknown or lowercase method, a target that is not origin-form
// or holds a control character, a space, a byte above 0x7e or a '%' without two hex digits,
// a version other than HTTP/1.0 and HTTP/1.1, a bare CR, a bare LF where CRLF is required,
// obsolete line folding, whitespace before a colon, an invalid field-name character, a
// control character in a field value, Content-Length given twice (even with one value) or
// not a decimal number, Content-Length with Transfer-Encoding, Host missing in HTTP/1.1 or
// given twice. The one leniency kept: up to kMaxLeadingEmptyLines empty lines before the
// request line are skipped (RFC 9112 §2.2 says a server SHOULD ignore at least one; some
// clients send a CRLF after a body).

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "http/http_message.hpp"

namespace sindyrl {

struct ParserLimits {
  size_t max_target_bytes = 8192;   // the request-target; longer: 414
  size_t max_header_bytes = 16384;  // the header section (after the request line); more: 431
  size_t max_headers = 100;         // header lines; more: 431
};

inline constexpr int kMaxLeadingEmptyLines = 4;

// What was wrong with a request's framing: the status (400, 414, 431) and one sentence.
struct ParseError {
  int status = 400;
  std::string message;
};

class RequestParser {
 public:
  enum class Status {
    kNeedMore,         // everything given was consumed; send more
    kHeadComplete,     // request() holds the head; call ReadBody() or stop here
    kMessageComplete,  // request() holds the whole message
    kError,            // error() says what was wrong; the connection must close
  };

  explicit RequestParser(ParserLimits limits = {});

  // Consumes bytes of the current message from `data` and sets *consumed to how many; the
  // rest belongs to the next message. Returns kHeadComplete once (the head's last byte was
  // consumed); after ReadBody(), kMessageComplete once the body is in.
  Status Feed(std::string_view data, size_t* consumed);
  // After kHeadComplete: read request().content_length bytes of body (none when absent).
  // Not for a request with Transfer-Encoding, which this parser cannot frame.
  void ReadBody();
  // Ready for the next message (the limits stay).
  void Reset();

  HttpRequest& request() { return request_; }
  const HttpRequest& request() const { return request_; }
  const ParseError& error() const { return error_; }
  // Whether any byte of a message (other than skipped empty lines) has arrived.
  bool started() const { return state_ != State::kStart || leading_empty_lines_ > 0; }
  // The method and target as far as they were read (for the log line of a refused request).
  std::string_view partial_method() const { return request_.method; }
  std::string_view partial_target() const { return target_; }

 private:
  enum class State {
    kStart,    // before the request line (empty lines skipped)
    kStartLf,  // an empty line's CR was read
    kMethod,
    kTarget,
    kVersion,
    kRequestLineLf,  // the request line's CR was read
    kFieldStart,     // the first byte of a field line, or the CR of the empty line
    kFieldName,
    kFieldValue,
    kFieldLf,  // a field line's CR was read
    kHeadLf,   // the empty line's CR was read
    kHeadDone,
    kBody,
    kDone,
    kError,
  };

  Status Fail(int status, std::string message);
  bool Reject(int status, std::string message);  // Fail(), and false for Step()
  // One byte of the head; false on an error. It counts the header section's bytes and hands
  // the byte to the step of the state it is in.
  bool Step(char c);
  bool StepStart(char c);    // kStart: an empty line's CR, or the method's first byte
  bool StepStartLf(char c);  // kStartLf
  bool StepMethod(char c);   // kMethod: up to the space
  bool StepTarget(char c);   // kTarget: up to the space, checked byte by byte
  bool StepVersion(char c);  // kVersion: up to the CR
  bool StepFieldStart(char c);
  bool StepFieldName(char c);   // up to the colon
  bool StepFieldValue(char c);  // up to the CR, leading whitespace dropped
  bool EndRequestLine();
  bool EndField();
  bool EndHead();
  bool CheckTarget();

  ParserLimits limits_;
  State state_ = State::kStart;
  HttpRequest request_;
  ParseError error_;
  std::string target_;
  std::string version_;
  std::string name_;
  std::string value_;
  int leading_empty_lines_ = 0;
  int pending_hex_ = 0;  // hex digits still due after a '%' in the target
  size_t header_bytes_ = 0;
  uint64_t body_left_ = 0;
  int host_count_ = 0;
};

}  // namespace sindyrl
