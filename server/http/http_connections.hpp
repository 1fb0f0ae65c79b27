#pragma once
// How sindyrld's httplib server holds connections. httplib 0.11 serves each keep-alive
// connection on a worker of a fixed pool until the client goes idle past the keep-alive
// timeout, applies its read timeout to each recv() (a client sending a byte every few seconds
// keeps a worker indefinitely), and queues new connections without bound behind busy workers.
// Here instead:
// - each open connection has its own thread, up to max_connections (more: 503 at once, from
//   the accept thread), so idle or slow clients hold a thread, not a request slot (the request
//   slots, --threads, are a semaphore in the dispatcher);
// - a request (line, headers, body) must arrive whole within read_timeout of its first byte
//   (of the accept, for a connection's first request): past it, 408 and close;
// - between requests a connection may idle for keep_alive_timeout; once 3/4 of
//   max_connections are open, connections idle for more than kEvictAfter are closed and
//   answers carry Connection: close.
// Include only from server/http*.cpp (httplib.h defines `_res`; see NOTES.md).

#include <httplib.h>
#undef _res

#include <cstddef>

#include "metrics/metrics.hpp"

namespace sindyrl {

struct ConnectionOptions {
  int max_connections = 256;
  double read_timeout = 10.0;          // seconds for one whole request
  double keep_alive_timeout = 5.0;     // seconds a connection may idle between requests
  double write_timeout = 10.0;         // seconds for one whole response
  size_t keep_alive_max_count = 1000;  // requests per connection
};

// Idle connections are evicted under pressure after this long (seconds) without a request:
// long enough that a client between two requests of a burst keeps its connection.
inline constexpr double kEvictAfter = 0.5;
// Connection threads started before any connection arrives.
inline constexpr size_t kSpareThreads = 32;

class GuardedServer : public httplib::Server {
 public:
  GuardedServer(ConnectionOptions options, ConnectionCounters* counters);

  // Whether the request this thread is reading ran out of time (the error handler turns the
  // 400 httplib then writes into a 408).
  static bool RequestTimedOut();
  // After binding: httplib listens with a backlog of 5, so a burst of more connections than
  // that, arriving while the accept thread is busy, has SYNs dropped and retried a second
  // later. False when the socket is not bound or listen() fails.
  bool SetListenBacklog(int backlog);
  const ConnectionOptions& connection_options() const { return options_; }

 private:
  bool process_and_close_socket(socket_t sock) override;
  void Refuse(socket_t sock);
  bool Stopping() const { return svr_sock_ == INVALID_SOCKET; }
  bool UnderPressure() const;

  ConnectionOptions options_;
  ConnectionCounters* counters_;
  int high_water_;
};

}  // namespace sindyrl
