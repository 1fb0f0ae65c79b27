#pragma once
// The HTTP transport of sindyrld (cpp-httplib behind a pimpl: only http_server.cpp includes
// httplib.h). Lifecycle: Bind() in the main thread, Listen() in another thread, Stop() from
// any thread (e.g. the one that waits for SIGTERM); Listen() then returns once the workers
// are done.

#include <cstddef>
#include <memory>
#include <string>

namespace sindyrl {

class SessionRegistry;

struct HttpServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                     // 0: any free port
  int threads = 8;                     // each keep-alive connection holds one
  size_t max_body_bytes = 16u << 20;   // larger bodies get 413 payload_too_large
  int keep_alive_timeout_seconds = 1;  // also bounds how long Stop() waits for idle clients
};

class HttpServer {
 public:
  explicit HttpServer(HttpServerOptions options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds and starts listening on the socket (connections queue from here on); returns the
  // bound port. Throws std::runtime_error naming the address when it cannot bind.
  int Bind();
  // Accepts and serves until Stop(). False when the server failed.
  bool Listen();
  // Safe before, during and after Listen().
  void Stop();

  SessionRegistry& registry();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sindyrl
