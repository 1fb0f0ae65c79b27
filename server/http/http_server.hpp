#pragma once
// sindyrld's HTTP/1.1 connection server: our own, on POSIX sockets, because cpp-httplib 0.11
// (Debian's, which cannot be upgraded) parses leniently enough to be smuggled through and
// cannot be hooked before it parses (docs/design.md, "The HTTP layer").
//
// - A listener thread accepts; each open connection has a thread of its own, up to
//   max_connections (and max_connections_per_address from one address); past either, 503
//   from the listener at once. Idle threads beyond a few spares exit.
// - Requests are parsed by RequestParser (strict, RFC 9112) and answered in order, each once;
//   a framing error is answered 400/414/431 and closes the connection, as does any refusal
//   before the body is read.
// - A request must arrive whole within read_timeout of its first byte (a connection's first:
//   of the accept), else 408 and close; between requests a connection may idle for
//   keep_alive_timeout, less under pressure (3/4 of max_connections open: connections idle
//   for kEvictAfter are closed and answers carry Connection: close); an answer must be
//   written within write_timeout.
// - Stop(): the listening socket closes, idle connections close, requests being received or
//   worked on are answered first; Listen() returns once every connection is done.
//
// Lifecycle: Bind() in the main thread, Listen() in another, Stop() from any thread.

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>

#include "core/error.hpp"
#include "http/connection_counters.hpp"
#include "http/http_handler.hpp"
#include "http/request_parser.hpp"

namespace sindyrl {

struct HttpServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                        // 0: any free port
  int max_connections = 256;              // open at once; more: 503
  int max_connections_per_address = 128;  // open at once from one client address; more: 503
  size_t max_body_bytes = 16u << 20;      // a larger Content-Length: 413 before the body
  double read_timeout = 10.0;             // seconds for a whole request; later: 408
  double keep_alive_timeout = 5.0;        // seconds idle between requests
  double write_timeout = 10.0;            // seconds for a whole response (a chunk, streamed)
  size_t max_requests_per_connection = 1000;
  // Connection threads kept waiting for connections; more are made on demand and exit after
  // thread_idle_exit seconds without one.
  size_t spare_threads = 4;
  double thread_idle_exit = 10.0;
  ParserLimits parser;
  // The first field that is wrong ("max_connections"), or nothing.
  Issue Validate() const;
};

// Idle connections are evicted under pressure after this long (seconds) without a request:
// long enough that a client between two requests of a burst keeps its connection.
inline constexpr double kEvictAfter = 0.5;

class HttpServer {
 public:
  // Neither is owned; both outlive the server. Throws std::invalid_argument with the
  // Sentence() of options.Validate()'s issue.
  HttpServer(HttpServerOptions options, HttpHandler* handler, ConnectionCounters* counters);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds and listens (connections queue from here on, SO_REUSEADDR and never
  // SO_REUSEPORT, so a second daemon on the port fails to bind); returns the bound port.
  // Throws std::runtime_error naming the address when it cannot bind.
  int Bind();
  // Accepts and serves until Stop(), then waits for the open connections. False when the
  // server failed (not bound, or accepting failed).
  bool Listen();
  // Safe before, during and after Listen(), from any thread.
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sindyrl
