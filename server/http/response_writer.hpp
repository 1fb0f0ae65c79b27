#pragma once
// Response bytes: the status line and header fields, chunked framing, and a StreamSink that
// frames a producer's writes as chunks. No sockets here: the sink writes through a function.

#include <cstddef>
#include <functional>
#include <string>
#include <string_view>

#include "http/http_message.hpp"

namespace sindyrl {

struct ResponseFraming {
  bool head_request = false;  // HEAD: the fields of the GET answer, no body
  bool keep_alive = false;    // false: Connection: close
  int minor_version = 1;      // of the request; an HTTP/1.0 keep-alive says so
  double keep_alive_timeout = 5;
  size_t keep_alive_left = 0;  // requests this connection may still make
  std::string date;            // the Date field's value (HttpDate)
};

// "HTTP/1.1 200 OK\r\n...\r\n\r\n". A streamed response is chunked in HTTP/1.1 and delimited
// by the close in HTTP/1.0; a 204 has no Content-Length. CR and LF in a field value become
// spaces (an answer's fields must not split).
std::string FormatResponseHead(const HttpResponse& response, const ResponseFraming& framing);
// IMF-fixdate of now, e.g. "Sun, 06 Nov 1994 08:49:37 GMT".
std::string HttpDate();

// One chunk ("1a\r\n" data "\r\n"); nothing for empty data (that would end the body).
std::string Chunk(std::string_view data);
inline constexpr std::string_view kLastChunk = "0\r\n\r\n";

// Frames a producer's writes: chunks in HTTP/1.1, raw bytes in HTTP/1.0. `write` sends bytes
// whole or returns false; `open` says whether the client and the server are still there.
class FramedSink : public StreamSink {
 public:
  FramedSink(bool chunked, std::function<bool(std::string_view)> write, std::function<bool()> open)
      : chunked_(chunked), write_(std::move(write)), open_(std::move(open)) {}
  bool Write(std::string_view data) override;
  bool Open() override { return ok_ && open_(); }
  // After the producer returned: the last chunk, when the body was chunked and nothing
  // failed. False when the stream did not end cleanly.
  bool Finish();

 private:
  bool chunked_;
  std::function<bool(std::string_view)> write_;
  std::function<bool()> open_;
  bool ok_ = true;
};

}  // namespace sindyrl
