#pragma once
// The HTTP transport of sindyrld (cpp-httplib behind a pimpl: only http_server.cpp includes
// httplib.h). Lifecycle: Bind() in the main thread, Listen() in another thread, Stop() from
// any thread (e.g. the one that waits for SIGTERM); Listen() then returns once the workers
// are done.

#include <cstddef>
#include <memory>
#include <string>

#include "auth/auth.hpp"
#include "limits/budget.hpp"
#include "registry/session_registry.hpp"

namespace sindyrl {

struct HttpServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                     // 0: any free port
  int threads = 8;                     // requests handled at once (the others wait for a slot)
  int max_connections = 256;           // open at once, each on its own thread; more: 503
  size_t max_body_bytes = 16u << 20;   // larger bodies get 413 payload_too_large
  int read_timeout_seconds = 10;       // a whole request (line, headers, body); later: 408
  int keep_alive_timeout_seconds = 5;  // idle between requests; sooner under pressure
  int write_timeout_seconds = 10;      // a whole response
  RegistryOptions registry;            // node id, session limits
  SessionLimits limits;                // buffer, planning budget, history: 429
  // Bearer tokens → tenants; null: one anonymous tenant and no authentication.
  std::shared_ptr<const Authenticator> auth;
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
