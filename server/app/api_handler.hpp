#pragma once
// sindyrld's HttpHandler: the request gate, the router, and per answer one access-log line
// (peer address, method, path, status, time; never a header or the query) and the request
// metrics by route pattern.

#include <memory>
#include <optional>

#include "app/request_gate.hpp"
#include "app/router.hpp"
#include "http/http_handler.hpp"
#include "metrics/metrics.hpp"

namespace sindyrl {

class ApiHandler : public HttpHandler {
 public:
  // None is owned. `log_tenants`: the access log names the tenant (with --tokens).
  ApiHandler(Router* router, RequestGate gate, Metrics* metrics, bool log_tenants)
      : router_(router), gate_(std::move(gate)), metrics_(metrics), log_tenants_(log_tenants) {}

  std::optional<HttpResponse> Admit(HttpRequest& request) override;
  HttpResponse Handle(HttpRequest& request) override;
  void Answered(const HttpRequest& request, const HttpResponse& response, double seconds) override;

 private:
  Router* router_;
  RequestGate gate_;
  Metrics* metrics_;
  bool log_tenants_;
};

}  // namespace sindyrl
