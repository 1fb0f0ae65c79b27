#include "http/connection.hpp"

#include <malloc.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <optional>

#include "http/request_parser.hpp"
#include "http/response_writer.hpp"
#include "spdlog/spdlog.h"

namespace sindyrl {
namespace {

using Clock = std::chrono::steady_clock;

// Waits are cut into slices so a stopping server or an eviction is noticed quickly.
constexpr int kSliceMs = 100;
// A connection accepted just before a stop gets this long to start its request.
constexpr std::chrono::seconds kStopGrace{1};
// After an answer that leaves bytes unread (an error, a refused body), the socket is shut
// for writing and what the client still sends is read and dropped before it is closed:
// closing with unread bytes would reset the connection, and a client still sending (most
// send the whole body before they read) would get a broken pipe instead of the answer. The
// drain ends once a refused body with a Content-Length is in, after kLingerSeconds without a
// byte, after --read-timeout in all, when the server stops, and after max(kLingerBytes,
// kLingerBodies × --max-body-bytes) bytes (kLingerBytes when the length is unknown): a body
// up to four times the limit is read to its end.
constexpr double kLingerSeconds = 1.0;
constexpr size_t kLingerBytes = 4u << 20;
constexpr size_t kLingerBodies = 4;
constexpr size_t kReadBytes = 16384;
// A connection keeps at most this much buffer between requests: one large body must not hold
// its size for the connection's life (each of --max-connections could hold --max-body-bytes).
constexpr size_t kKeptBufferBytes = 64u << 10;

Clock::time_point After(double seconds) {
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

// Milliseconds to wait now: a slice, less near the deadline, -1 once it has passed.
int SliceUntil(Clock::time_point deadline) {
  const auto left =
      std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  if (left <= 0) return -1;
  return static_cast<int>(std::min<long long>(left, kSliceMs));
}

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string Seconds(double s) { return fmt::format("{:g} s", s); }

bool IsBodylessMethod(const std::string& method) {
  return method == "GET" || method == "HEAD" || method == "OPTIONS";
}

class Connection {
 public:
  Connection(int fd, std::string peer, Clock::time_point accepted, const ConnectionEnv& env)
      : fd_(fd),
        peer_(std::move(peer)),
        accepted_(accepted),
        env_(env),
        o_(*env.options),
        parser_(o_.parser) {}

  void Serve() {
    for (size_t served = 0; served < o_.max_requests_per_connection; ++served) {
      served_ = served;
      const bool first = served == 0;
      const Wait w = WaitForRequest(first);
      if (w == Wait::kTimeout) {
        if (first) {
          ++env_.counters->request_timeouts;
          WriteTimeout("no request arrived within " + Seconds(o_.read_timeout) +
                       " (--read-timeout)");
        } else {
          ++env_.counters->idle_timeouts;
        }
        break;
      }
      if (w == Wait::kEvict) ++env_.counters->evicted;
      if (w != Wait::kReady) break;
      const bool more = ServeOne(first);
      ReleaseBuffers();
      if (!more) break;
    }
    Close();
  }

 private:
  enum class Wait { kReady, kClosed, kTimeout, kEvict, kStop };
  enum class Fill { kData, kClosed, kTimeout };

  bool Buffered() const { return in_pos_ < in_.size(); }

  // Until the next request's first byte is here. Between requests: at most
  // keep_alive_timeout, kStop at once when the server stops, kEvict when under pressure
  // after kEvictAfter. A connection's first request: until read_timeout after the accept,
  // and kStopGrace after a stop (its client is likely still writing it).
  Wait WaitForRequest(bool first) {
    const Clock::time_point deadline =
        first ? accepted_ + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(o_.read_timeout))
              : After(o_.keep_alive_timeout);
    const Clock::time_point idle_since = Clock::now();
    std::optional<Clock::time_point> stop_seen;
    while (!Buffered()) {
      if (env_.stopping()) {
        if (!first) return Wait::kStop;
        if (!stop_seen) stop_seen = Clock::now();
        if (Clock::now() - *stop_seen > kStopGrace) return Wait::kStop;
      }
      if (!first && env_.under_pressure() && SecondsSince(idle_since) > kEvictAfter) {
        return Wait::kEvict;
      }
      const int ms = SliceUntil(deadline);
      if (ms < 0) return Wait::kTimeout;
      pollfd p{fd_, POLLIN, 0};
      const int r = poll(&p, 1, ms);
      if (r < 0 && errno != EINTR) return Wait::kClosed;
      if (r > 0) {
        const Fill f = ReadNow();
        if (f == Fill::kClosed) return Wait::kClosed;
      }
    }
    return Wait::kReady;
  }

  // After an answer: the request (its body) goes now, not when the next one arrives, and a
  // receive buffer grown past kKeptBufferBytes is given back, keeping what is not parsed yet.
  // After a large body, the C library's arenas are trimmed too: glibc keeps what a thread
  // freed in that thread's arena, and an idle connection's arena is not trimmed by itself
  // (docs/design.md, "Budget and fairness": measured against jemalloc and mimalloc).
  void ReleaseBuffers() {
    const bool large = parser_.request().body.size() > kKeptBufferBytes;
    parser_.Reset();
    if (in_.capacity() > kKeptBufferBytes) {
      std::string rest(std::string_view(in_).substr(in_pos_));
      in_.swap(rest);
      in_pos_ = 0;
    }
#ifdef __GLIBC__
    if (large) malloc_trim(0);
#endif
  }

  // One recv() of what is there (the socket is readable or the call returns EAGAIN).
  Fill ReadNow() {
    char buf[kReadBytes];
    const ssize_t n = recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) {
      if (!Buffered()) {
        in_.clear();
        in_pos_ = 0;
      }
      in_.append(buf, static_cast<size_t>(n));
      return Fill::kData;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return Fill::kData;
    return Fill::kClosed;
  }

  // More bytes by `deadline`. No stop check: a request that has begun to arrive is read to
  // its end (or its deadline) and answered even while the server stops.
  Fill Read(Clock::time_point deadline) {
    const size_t before = in_.size() - in_pos_;
    while (in_.size() - in_pos_ == before) {
      const int ms = SliceUntil(deadline);
      if (ms < 0) return Fill::kTimeout;
      pollfd p{fd_, POLLIN, 0};
      const int r = poll(&p, 1, ms);
      if (r < 0 && errno != EINTR) return Fill::kClosed;
      if (r <= 0) continue;
      if (ReadNow() == Fill::kClosed) return Fill::kClosed;
    }
    return Fill::kData;
  }

  // Feeds the parser what is buffered and reads more until it has something to say; kNeedMore
  // (with *end) when the bytes stopped coming.
  RequestParser::Status Parse(Clock::time_point deadline, Fill* end) {
    while (true) {
      size_t consumed = 0;
      const RequestParser::Status s =
          parser_.Feed(std::string_view(in_).substr(in_pos_), &consumed);
      in_pos_ += consumed;
      if (s != RequestParser::Status::kNeedMore) return s;
      const Fill f = Read(deadline);
      if (f != Fill::kData) {
        *end = f;
        return RequestParser::Status::kNeedMore;
      }
    }
  }

  // Sends a and then b whole by `deadline`; false when the client went or the time ran out.
  bool WriteAll(std::string_view a, std::string_view b, Clock::time_point deadline) {
    while (!a.empty() || !b.empty()) {
      const int ms = SliceUntil(deadline);
      if (ms < 0) return false;
      pollfd p{fd_, POLLOUT, 0};
      const int r = poll(&p, 1, ms);
      if (r < 0 && errno != EINTR) return false;
      if (r <= 0) continue;
      iovec iov[2] = {{const_cast<char*>(a.data()), a.size()},
                      {const_cast<char*>(b.data()), b.size()}};
      msghdr msg{};
      msg.msg_iov = a.empty() ? iov + 1 : iov;
      msg.msg_iovlen = a.empty() ? 1 : 2;
      const ssize_t n = sendmsg(fd_, &msg, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
        return false;
      }
      size_t sent = static_cast<size_t>(n);
      const size_t from_a = std::min(sent, a.size());
      a.remove_prefix(from_a);
      sent -= from_a;
      b.remove_prefix(std::min(sent, b.size()));
    }
    return true;
  }

  // Whether the client has not closed its side (bytes it sent are left unread).
  bool PeerOpen() const {
    pollfd p{fd_, POLLIN | POLLRDHUP, 0};
    if (poll(&p, 1, 0) <= 0) return true;
    return (p.revents & (POLLRDHUP | POLLHUP | POLLERR)) == 0;
  }

  void WriteTimeout(const std::string& message) {
    HttpResponse r = ErrorResponse(408, "request_timeout", message);
    ResponseFraming f;
    f.date = HttpDate();
    WriteAll(FormatResponseHead(r, f), r.body, After(o_.write_timeout));
    // No lingering: a client this slow would hold the connection for the whole linger.
    linger_ = false;
  }

  // The request's head did not arrive whole or its body did not: 408 on a timeout, nothing
  // when the client went.
  bool Incomplete(Fill end) {
    if (end == Fill::kTimeout) {
      ++env_.counters->request_timeouts;
      WriteTimeout("the request did not arrive whole within " + Seconds(o_.read_timeout) +
                   " (--read-timeout)");
    }
    return false;
  }

  // Refusals the transport makes itself, after the handler admitted the head.
  std::optional<HttpResponse> CheckFraming(const HttpRequest& req) const {
    if (req.transfer_encoding) {
      HttpResponse r = ErrorResponse(411, "length_required",
                                     "Transfer-Encoding '" +
                                         Shown(req.Header("transfer-encoding").value_or("")) +
                                         "' is not accepted; send the body with a Content-Length");
      r.close = true;
      return r;
    }
    if (req.content_length && *req.content_length > o_.max_body_bytes) {
      HttpResponse r = ErrorResponse(413, "payload_too_large",
                                     "the body has " + std::to_string(*req.content_length) +
                                         " bytes; this daemon accepts at most " +
                                         std::to_string(o_.max_body_bytes) + " (--max-body-bytes)");
      r.close = true;
      return r;
    }
    return std::nullopt;
  }

  // One request and its answer; false when the connection closes after it.
  bool ServeOne(bool first) {
    const Clock::time_point deadline =
        first ? accepted_ + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(o_.read_timeout))
              : After(o_.read_timeout);
    parser_.Reset();
    Fill end = Fill::kData;
    RequestParser::Status s = Parse(deadline, &end);
    if (s == RequestParser::Status::kNeedMore) return Incomplete(end);
    HttpRequest& req = parser_.request();
    req.peer = peer_;
    req.start = Clock::now();
    if (s == RequestParser::Status::kError) {
      ++env_.counters->bad_requests;
      if (req.path.empty()) req.path = std::string(parser_.partial_target());
      HttpResponse r =
          ErrorResponse(parser_.error().status, "bad_request", parser_.error().message);
      linger_ = true;
      Respond(req, r, false);
      return false;
    }
    std::optional<HttpResponse> refusal;
    try {
      refusal = env_.handler->Admit(req);
    } catch (const std::exception& e) {
      spdlog::error("{} {}: exception while admitting the request: {}", req.method,
                    Shown(req.path, 200), e.what());
      refusal = ErrorResponse(500, "internal", "internal error; the daemon logged the details");
    }
    if (!refusal) refusal = CheckFraming(req);
    if (refusal) {
      Linger(req);
      Respond(req, *refusal, false);
      return false;
    }
    // A GET, HEAD or OPTIONS body is not read: answer, then close rather than read it as the
    // next request.
    const bool skip_body = IsBodylessMethod(req.method) && req.content_length.value_or(0) > 0;
    if (skip_body) {
      Linger(req);
    } else {
      if (req.expect_continue && req.minor_version == 1 && req.content_length.value_or(0) > 0) {
        if (!WriteAll("HTTP/1.1 100 Continue\r\n\r\n", {}, After(o_.write_timeout))) return false;
      }
      parser_.ReadBody();
      s = Parse(deadline, &end);
      if (s != RequestParser::Status::kMessageComplete) return Incomplete(end);
    }
    HttpResponse r;
    try {
      r = env_.handler->Handle(req);
    } catch (const std::exception& e) {
      spdlog::error("{} {}: exception escaped the handler: {}", req.method, Shown(req.path, 200),
                    e.what());
      r = ErrorResponse(500, "internal", "internal error; the daemon logged the details");
    }
    const bool keep = req.keep_alive && !r.close && !skip_body && !r.stream && !env_.stopping() &&
                      !env_.under_pressure() && served_ + 1 < o_.max_requests_per_connection;
    return Respond(req, r, keep) && keep;
  }

  // Writes the answer (a streamed one: runs its producer), then tells the handler.
  bool Respond(const HttpRequest& req, const HttpResponse& r, bool keep) {
    ResponseFraming f;
    f.head_request = req.method == "HEAD";
    f.keep_alive = keep;
    f.minor_version = req.minor_version;
    f.keep_alive_timeout = o_.keep_alive_timeout;
    f.keep_alive_left = o_.max_requests_per_connection - served_ - 1;
    f.date = HttpDate();
    const std::string head = FormatResponseHead(r, f);
    const bool body = !f.head_request && !r.stream && r.status != 204;
    bool ok = WriteAll(head, body ? std::string_view(r.body) : std::string_view(),
                       After(o_.write_timeout));
    if (ok && r.stream && !f.head_request) {
      FramedSink sink(
          req.minor_version >= 1,
          [this](std::string_view data) { return WriteAll(data, {}, After(o_.write_timeout)); },
          [this] { return !env_.stopping() && PeerOpen(); });
      try {
        r.stream(sink);
      } catch (const std::exception& e) {
        spdlog::error("{} {}: exception in a streamed answer: {}", req.method, Shown(req.path, 200),
                      e.what());
      }
      ok = sink.Finish();
    }
    env_.handler->Answered(req, r, SecondsSince(req.start));
    return ok;
  }

  // The connection closes after this answer with req's body unread: drain it in Close().
  void Linger(const HttpRequest& req) {
    linger_ = true;
    const size_t buffered = in_.size() - in_pos_;
    if (req.content_length) {
      unread_body_ = *req.content_length > buffered ? *req.content_length - buffered : 0;
    }
  }

  void Close() {
    shutdown(fd_, SHUT_WR);
    char buf[kReadBytes];
    const uint64_t limit = o_.max_body_bytes;
    const uint64_t bodies = limit > UINT64_MAX / kLingerBodies ? UINT64_MAX : kLingerBodies * limit;
    // A length unknown (a framing error, Transfer-Encoding): what arrives within kLingerBytes.
    const uint64_t want = linger_ ? std::min(unread_body_.value_or(kLingerBytes),
                                             std::max<uint64_t>(kLingerBytes, bodies))
                                  : 0;
    if (want > 0) {
      const Clock::time_point end = After(o_.read_timeout);
      Clock::time_point quiet = After(kLingerSeconds);
      uint64_t dropped = 0;
      while (dropped < want && !env_.stopping()) {
        const int ms = SliceUntil(std::min(end, quiet));
        if (ms < 0) break;
        pollfd p{fd_, POLLIN, 0};
        const int r = poll(&p, 1, ms);
        if (r < 0 && errno != EINTR) break;
        if (r <= 0) continue;
        const ssize_t n = recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
        if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) break;
        if (n > 0) {
          dropped += static_cast<size_t>(n);
          quiet = After(kLingerSeconds);
        }
      }
    } else {
      // What has arrived, so close() does not reset the connection before the answer is read.
      for (int i = 0; i < 16 && recv(fd_, buf, sizeof buf, MSG_DONTWAIT) > 0; ++i) {
      }
    }
    close(fd_);
  }

  const int fd_;
  const std::string peer_;
  const Clock::time_point accepted_;
  const ConnectionEnv& env_;
  const HttpServerOptions& o_;
  RequestParser parser_;
  std::string in_;  // received bytes; those before in_pos_ are parsed
  size_t in_pos_ = 0;
  size_t served_ = 0;  // requests answered before the current one
  bool linger_ = false;
  std::optional<uint64_t> unread_body_;  // of a refused request; nullopt: its length is unknown
};

}  // namespace

void ServeConnection(int fd, const std::string& peer, Clock::time_point accepted,
                     const ConnectionEnv& env) {
  Connection(fd, peer, accepted, env).Serve();
}

void RefuseConnection(int fd, const HttpResponse& response) {
  ResponseFraming f;
  f.date = HttpDate();
  const std::string bytes = FormatResponseHead(response, f) + response.body;
  [[maybe_unused]] const ssize_t n =
      send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  shutdown(fd, SHUT_WR);
  char buf[4096];
  for (int i = 0; i < 16 && recv(fd, buf, sizeof buf, MSG_DONTWAIT) > 0; ++i) {
  }
  close(fd);
}

}  // namespace sindyrl
