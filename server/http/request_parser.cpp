#include "http/request_parser.hpp"

#include <algorithm>
#include <limits>

#include "http/percent.hpp"

namespace sindyrl {
namespace {

// RFC 9110 §5.6.2: the characters of a token (methods, field names).
bool IsTchar(char c) {
  if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9')) return true;
  switch (c) {
    case '!':
    case '#':
    case '$':
    case '%':
    case '&':
    case '\'':
    case '*':
    case '+':
    case '-':
    case '.':
    case '^':
    case '_':
    case '`':
    case '|':
    case '~':
      return true;
    default:
      return false;
  }
}

// Field values: VCHAR, obs-text, SP and HTAB (RFC 9110 §5.5).
bool IsFieldValueByte(char c) {
  const auto u = static_cast<unsigned char>(c);
  return c == ' ' || c == '\t' || (u >= 0x21 && u != 0x7f);
}

constexpr size_t kMaxMethodBytes = 16;
constexpr size_t kVersionBytes = 8;  // "HTTP/1.1"

std::string Lower(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

std::string Upper(std::string s) {
  for (char& c : s) {
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  }
  return s;
}

std::string MethodList() {
  std::string list;
  for (std::string_view m : kRoutedMethods) list += (list.empty() ? "" : ", ") + std::string(m);
  return list;
}

bool IsRoutedMethod(std::string_view method) {
  return std::find(std::begin(kRoutedMethods), std::end(kRoutedMethods), method) !=
         std::end(kRoutedMethods);
}

// Whether the comma-separated list `value` holds `token` (case-insensitive, OWS around).
bool ListHas(std::string_view value, std::string_view token) {
  size_t pos = 0;
  while (pos <= value.size()) {
    size_t comma = value.find(',', pos);
    if (comma == std::string_view::npos) comma = value.size();
    std::string_view item = value.substr(pos, comma - pos);
    while (!item.empty() && (item.front() == ' ' || item.front() == '\t')) item.remove_prefix(1);
    while (!item.empty() && (item.back() == ' ' || item.back() == '\t')) item.remove_suffix(1);
    if (item.size() == token.size() &&
        std::equal(item.begin(), item.end(), token.begin(), [](char a, char b) {
          return (a >= 'A' && a <= 'Z' ? a - 'A' + 'a' : a) == b;
        })) {
      return true;
    }
    pos = comma + 1;
  }
  return false;
}

}  // namespace

RequestParser::RequestParser(ParserLimits limits) : limits_(limits) {}

void RequestParser::Reset() {
  state_ = State::kStart;
  request_ = HttpRequest{};
  error_ = ParseError{};
  target_.clear();
  version_.clear();
  name_.clear();
  value_.clear();
  leading_empty_lines_ = 0;
  pending_hex_ = 0;
  header_bytes_ = 0;
  body_left_ = 0;
  host_count_ = 0;
}

RequestParser::Status RequestParser::Fail(int status, std::string message) {
  state_ = State::kError;
  error_ = ParseError{status, std::move(message)};
  return Status::kError;
}

RequestParser::Status RequestParser::Feed(std::string_view data, size_t* consumed) {
  *consumed = 0;
  switch (state_) {
    case State::kError:
      return Status::kError;
    case State::kHeadDone:
      return Status::kHeadComplete;
    case State::kDone:
      return Status::kMessageComplete;
    case State::kBody: {
      const size_t n = static_cast<size_t>(std::min<uint64_t>(body_left_, data.size()));
      request_.body.append(data.data(), n);
      body_left_ -= n;
      *consumed = n;
      if (body_left_ > 0) return Status::kNeedMore;
      state_ = State::kDone;
      return Status::kMessageComplete;
    }
    default:
      break;
  }
  for (size_t i = 0; i < data.size(); ++i) {
    if (!Step(data[i])) {
      *consumed = i + 1;
      return Status::kError;
    }
    if (state_ == State::kHeadDone) {
      *consumed = i + 1;
      return Status::kHeadComplete;
    }
  }
  *consumed = data.size();
  return Status::kNeedMore;
}

void RequestParser::ReadBody() {
  if (state_ != State::kHeadDone) return;
  body_left_ = request_.content_length.value_or(0);
  state_ = body_left_ > 0 ? State::kBody : State::kDone;
}

bool RequestParser::Reject(int status, std::string message) {
  Fail(status, std::move(message));
  return false;
}

bool RequestParser::Step(char c) {
  const bool in_head = state_ >= State::kFieldStart && state_ <= State::kHeadLf;
  if (in_head && ++header_bytes_ > limits_.max_header_bytes) {
    return Reject(431, "the header section is larger than " +
                           std::to_string(limits_.max_header_bytes) + " bytes");
  }
  switch (state_) {
    case State::kStart:
      return StepStart(c);
    case State::kStartLf:
      return StepStartLf(c);
    case State::kMethod:
      return StepMethod(c);
    case State::kTarget:
      return StepTarget(c);
    case State::kVersion:
      return StepVersion(c);
    case State::kRequestLineLf:
      if (c != '\n') return Reject(400, "a bare CR in the request line (lines end with CRLF)");
      state_ = State::kFieldStart;
      return true;
    case State::kFieldStart:
      return StepFieldStart(c);
    case State::kFieldName:
      return StepFieldName(c);
    case State::kFieldValue:
      return StepFieldValue(c);
    case State::kFieldLf:
      if (c != '\n') {
        return Reject(400,
                      "a bare CR in the header field '" + Shown(name_) + "' (lines end with CRLF)");
      }
      state_ = State::kFieldStart;
      return EndField();
    case State::kHeadLf:
      if (c != '\n') return Reject(400, "a bare CR ends the header section (lines end with CRLF)");
      return EndHead();
    default:
      return Reject(400, "internal: the parser was fed in a state that takes no bytes");
  }
}

bool RequestParser::StepStart(char c) {
  if (c == '\r') {
    state_ = State::kStartLf;
    return true;
  }
  if (c == '\n') return Reject(400, "a bare LF before the request line (lines end with CRLF)");
  if (!IsTchar(c)) {
    return Reject(400,
                  "the request does not start with an HTTP method (is it TLS or another "
                  "protocol?)");
  }
  request_.method.push_back(c);
  state_ = State::kMethod;
  return true;
}

bool RequestParser::StepStartLf(char c) {
  if (c != '\n') return Reject(400, "a bare CR before the request line (lines end with CRLF)");
  if (++leading_empty_lines_ > kMaxLeadingEmptyLines) {
    return Reject(400, "more than " + std::to_string(kMaxLeadingEmptyLines) +
                           " empty lines before the request line");
  }
  state_ = State::kStart;
  return true;
}

bool RequestParser::StepMethod(char c) {
  if (c == ' ') {
    if (IsRoutedMethod(request_.method)) {
      state_ = State::kTarget;
      return true;
    }
    if (IsRoutedMethod(Upper(request_.method))) {
      return Reject(400, "the method '" + Shown(request_.method) +
                             "' is not one this daemon serves: methods are case-sensitive (" +
                             MethodList() + ")");
    }
    return Reject(400, "the method '" + Shown(request_.method) +
                           "' is not one this daemon serves (" + MethodList() + ")");
  }
  if (!IsTchar(c) || request_.method.size() >= kMaxMethodBytes) {
    return Reject(
        400, "the request line does not start with a method and a space (" + MethodList() + ")");
  }
  request_.method.push_back(c);
  return true;
}

bool RequestParser::StepTarget(char c) {
  if (c == ' ') {
    if (target_.empty()) {
      return Reject(400, "the request line must be METHOD TARGET VERSION with single spaces");
    }
    if (!CheckTarget()) return false;
    state_ = State::kVersion;
    return true;
  }
  if (c == '\r' || c == '\n') {
    return Reject(400, "the request line has no HTTP version (HTTP/0.9 is not served)");
  }
  const auto u = static_cast<unsigned char>(c);
  if (target_.empty() && c != '/') {
    return Reject(400, c == '*' ? "the request target '*' (asterisk-form) is not served; send "
                                  "a path starting with '/'"
                                : "the request target must be a path starting with '/' "
                                  "(origin-form), not an absolute URI or an authority");
  }
  if (u < 0x21 || u > 0x7e) {
    return Reject(400, "the request target holds the byte " + Shown(std::string_view(&c, 1)) +
                           "; percent-encode it");
  }
  if (c == '#') return Reject(400, "the request target holds a fragment ('#'); leave it out");
  if (pending_hex_ > 0) {
    if (HexDigitValue(c) < 0) {
      return Reject(400, "the request target has a '%' not followed by two hex digits");
    }
    --pending_hex_;
  } else if (c == '%') {
    pending_hex_ = 2;
  }
  if (target_.size() >= limits_.max_target_bytes) {
    return Reject(414, "the request target is longer than " +
                           std::to_string(limits_.max_target_bytes) + " bytes");
  }
  target_.push_back(c);
  return true;
}

bool RequestParser::StepVersion(char c) {
  if (c == '\r') return EndRequestLine();
  if (c == '\n') return Reject(400, "a bare LF ends the request line (lines end with CRLF)");
  if (c == ' ') return Reject(400, "the request line has more than three parts");
  if (version_.size() >= kVersionBytes) {
    return Reject(400,
                  "the HTTP version '" + Shown(version_ + c) + "...' is not HTTP/1.0 or HTTP/1.1");
  }
  version_.push_back(c);
  return true;
}

bool RequestParser::StepFieldStart(char c) {
  if (c == '\r') {
    state_ = State::kHeadLf;
    return true;
  }
  if (c == '\n') return Reject(400, "a bare LF in the header section (lines end with CRLF)");
  if (c == ' ' || c == '\t') {
    return Reject(400, request_.headers.empty()
                           ? "whitespace between the request line and the first header field"
                           : "a header line starts with whitespace (obsolete line folding is "
                             "not accepted)");
  }
  if (c == ':') return Reject(400, "a header line has an empty field name");
  if (!IsTchar(c)) return Reject(400, "a header field name starts with an invalid character");
  name_.assign(1, c);
  value_.clear();
  state_ = State::kFieldName;
  return true;
}

bool RequestParser::StepFieldName(char c) {
  if (c == ':') {
    state_ = State::kFieldValue;
    return true;
  }
  if (c == ' ' || c == '\t') {
    return Reject(400,
                  "whitespace between the header field name '" + Shown(name_) + "' and the colon");
  }
  if (c == '\r' || c == '\n') {
    return Reject(400, "the header line '" + Shown(name_) + "' has no colon");
  }
  if (!IsTchar(c)) {
    return Reject(400,
                  "the header field name '" + Shown(name_ + c) + "' holds an invalid character");
  }
  name_.push_back(c);
  return true;
}

bool RequestParser::StepFieldValue(char c) {
  if (c == '\r') {
    state_ = State::kFieldLf;
    return true;
  }
  if (c == '\n') {
    return Reject(400,
                  "a bare LF ends the header field '" + Shown(name_) + "' (lines end with CRLF)");
  }
  if (!IsFieldValueByte(c)) {
    return Reject(400, "the value of the header field '" + Shown(name_) + "' holds a control byte");
  }
  if (value_.empty() && (c == ' ' || c == '\t')) return true;  // leading OWS
  value_.push_back(c);
  return true;
}

bool RequestParser::CheckTarget() {
  if (pending_hex_ > 0) {
    Fail(400, "the request target has a '%' not followed by two hex digits");
    return false;
  }
  const size_t q = target_.find('?');
  request_.path = target_.substr(0, q);
  request_.raw_query = q == std::string::npos ? std::string() : target_.substr(q + 1);
  return true;
}

bool RequestParser::EndRequestLine() {
  if (version_ == "HTTP/1.1") {
    request_.minor_version = 1;
  } else if (version_ == "HTTP/1.0") {
    request_.minor_version = 0;
  } else {
    Fail(400, "the HTTP version '" + Shown(version_) + "' is not HTTP/1.0 or HTTP/1.1");
    return false;
  }
  state_ = State::kRequestLineLf;
  return true;
}

bool RequestParser::EndField() {
  while (!value_.empty() && (value_.back() == ' ' || value_.back() == '\t')) value_.pop_back();
  std::string name = Lower(name_);
  if (request_.headers.size() >= limits_.max_headers) {
    Fail(431,
         "the request has more than " + std::to_string(limits_.max_headers) + " header fields");
    return false;
  }
  if (name == "content-length") {
    if (request_.content_length) {
      Fail(400, "the request has two Content-Length fields");
      return false;
    }
    if (request_.transfer_encoding) {
      Fail(400,
           "the request has both Transfer-Encoding and Content-Length (only one may frame "
           "the body)");
      return false;
    }
    if (value_.empty() || value_.find_first_not_of("0123456789") != std::string::npos) {
      Fail(400, "Content-Length '" + Shown(value_) + "' is not a byte count");
      return false;
    }
    uint64_t n = 0;
    constexpr uint64_t kMax = std::numeric_limits<uint64_t>::max();
    for (char d : value_) {
      const uint64_t digit = static_cast<uint64_t>(d - '0');
      n = n > (kMax - digit) / 10 ? kMax : n * 10 + digit;  // saturates: still too large
    }
    request_.content_length = n;
  } else if (name == "transfer-encoding") {
    if (request_.content_length) {
      Fail(400,
           "the request has both Content-Length and Transfer-Encoding (only one may frame "
           "the body)");
      return false;
    }
    request_.transfer_encoding = true;
  } else if (name == "host") {
    if (++host_count_ > 1) {
      Fail(400, "the request has two Host fields");
      return false;
    }
  }
  request_.headers.emplace_back(std::move(name), std::move(value_));
  value_.clear();
  return true;
}

bool RequestParser::EndHead() {
  if (request_.minor_version == 1 && host_count_ == 0) {
    Fail(400, "an HTTP/1.1 request must have a Host field");
    return false;
  }
  const std::optional<std::string> connection = request_.Header("connection");
  const bool close = connection && ListHas(*connection, "close");
  const bool keep = connection && ListHas(*connection, "keep-alive");
  request_.keep_alive = !close && (request_.minor_version == 1 || keep);
  const std::optional<std::string> expect = request_.Header("expect");
  request_.expect_continue = expect && ListHas(*expect, "100-continue");
  request_.query = ParseQuery(request_.raw_query);
  state_ = State::kHeadDone;
  return true;
}

}  // namespace sindyrl
