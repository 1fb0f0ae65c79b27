#pragma once
// The request and response types sindyrld's HTTP layer hands between its parts: the parser
// fills an HttpRequest, the handler (gate, router) reads it and answers an HttpResponse, the
// connection writes that. No sockets here.

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/error.hpp"

namespace sindyrl {

// Header fields in the order received; names lowercased (field names are case-insensitive).
using HeaderFields = std::vector<std::pair<std::string, std::string>>;

struct HttpRequest {
  std::string method;  // one of kRoutedMethods, case as sent (methods are case-sensitive)
  // The request-target as sent, split at the first '?': both hold printable ASCII only, with
  // every '%' followed by two hex digits (the parser checks it). The path stays encoded so
  // that "%2F" in a segment is not a separator: the router decodes segment by segment.
  std::string path;
  std::string raw_query;
  std::multimap<std::string, std::string> query;  // raw_query decoded ('+' is a space)
  int minor_version = 1;                          // HTTP/1.<minor_version>: 0 or 1
  HeaderFields headers;
  std::optional<uint64_t> content_length;  // absent: no body (Transfer-Encoding is refused)
  bool transfer_encoding = false;          // a Transfer-Encoding field was sent
  bool keep_alive = true;                  // the client allows another request after this
  bool expect_continue = false;            // Expect: 100-continue
  std::string body;
  std::string peer;  // the client's address (never a header's claim)

  // Filled in on the way through the handler.
  int route = -1;      // the router's route index; -1: none matches
  std::string tenant;  // authenticated, or the anonymous tenant; empty before authentication
  std::chrono::steady_clock::time_point start;  // when the head was complete

  // The value of a field sent once, or nullopt when absent; `name` in lowercase. A field sent
  // several times: the values joined by ", " (RFC 9110 §5.3).
  std::optional<std::string> Header(std::string_view name) const;
  size_t HeaderCount(std::string_view name) const;
};

// Writes a streamed response body chunk by chunk (the next round's text/event-stream).
class StreamSink {
 public:
  virtual ~StreamSink() = default;
  // Sends `data` whole within the write timeout; false once the client has gone, a write
  // timed out or the server is stopping: the producer should then return.
  virtual bool Write(std::string_view data) = 0;
  // False once the client has closed its side or the server is stopping (checked without
  // writing, so a producer waiting for events can poll it).
  virtual bool Open() = 0;
};
// Runs on the connection's thread after the head is written, until it returns.
using StreamProducer = std::function<void(StreamSink&)>;

struct HttpResponse {
  int status = 200;
  std::string content_type;  // empty: no body (and no Content-Type)
  std::string body;
  HeaderFields headers;  // more fields (Allow, Location, WWW-Authenticate, ...)
  // Set: the body is produced by it (chunked in HTTP/1.1) and `body` is ignored.
  StreamProducer stream;
  bool close = false;  // the connection closes after this answer
};

// The methods the daemon routes; any other is a framing error (400 bad_request).
inline constexpr std::string_view kRoutedMethods[] = {"GET",   "HEAD",   "POST",   "PUT",
                                                      "PATCH", "DELETE", "OPTIONS"};

// The contract's error body: {"error": {"code", "message"}} with that status.
HttpResponse ErrorResponse(int status, std::string_view code, std::string_view message);
// The reason phrase of a status ("Not Found"); "Unknown" for one not used here.
std::string_view ReasonPhrase(int status);

// "a=1&b=%20" → {a: 1, b: " "}, each name and value through PercentDecode ('+' is a space);
// pairs without '=' have an empty value, empty pairs are skipped.
std::multimap<std::string, std::string> ParseQuery(std::string_view raw_query);
// Client-chosen bytes from the request line or a header, for a message or log line: printable
// ASCII as is, every other byte as %XX (core's ShownText, so a NUL or a newline cannot cut or
// split it), at most `max` characters.
inline std::string Shown(std::string_view bytes, size_t max = 64) {
  return ShownText(bytes, max, Notation::kPercent);
}

}  // namespace sindyrl
