#pragma once
// What the connection server asks of the application for each request. The server frames
// requests and answers and holds the connections; the handler decides what a request gets.

#include <optional>

#include "http/http_message.hpp"

namespace sindyrl {

class HttpHandler {
 public:
  virtual ~HttpHandler() = default;
  // The head has arrived, the body has not. nullopt: the server reads the body (within its
  // limits) and calls Handle(); an answer refuses the request before its body is read.
  virtual std::optional<HttpResponse> Admit(HttpRequest& request) = 0;
  // The whole request. Must not throw (an escaped exception is answered 500 and logged).
  virtual HttpResponse Handle(HttpRequest& request) = 0;
  // Every answer written or attempted, refusals and framing errors included (`request` then
  // holds what was parsed of it), after it was sent: for the access log and the metrics.
  virtual void Answered(const HttpRequest& request, const HttpResponse& response,
                        double seconds) = 0;
};

}  // namespace sindyrl
