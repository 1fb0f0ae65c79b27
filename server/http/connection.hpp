#pragma once
// One client connection of HttpServer: reads requests through RequestParser with the
// whole-request deadline, asks the handler, writes the answers in order, and closes the
// socket. Internal to server/http/ (http_server.cpp runs it on a connection thread).

#include <chrono>
#include <functional>
#include <string>

#include "http/connection_counters.hpp"
#include "http/http_handler.hpp"
#include "http/http_server.hpp"

namespace sindyrl {

struct ConnectionEnv {
  const HttpServerOptions* options = nullptr;
  HttpHandler* handler = nullptr;
  ConnectionCounters* counters = nullptr;
  std::function<bool()> stopping;        // the server is stopping
  std::function<bool()> under_pressure;  // so many connections are open that idle ones go
};

// Serves the connection on `fd` (accepted at `accepted` from `peer`) until it ends, then
// closes fd.
void ServeConnection(int fd, const std::string& peer,
                     std::chrono::steady_clock::time_point accepted, const ConnectionEnv& env);

// A whole answer written without blocking on a socket nobody reads from (the listener's
// 503), then the socket closed.
void RefuseConnection(int fd, const HttpResponse& response);

}  // namespace sindyrl
