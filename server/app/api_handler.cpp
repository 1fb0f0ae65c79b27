#include "app/api_handler.hpp"

#include "spdlog/spdlog.h"

namespace sindyrl {

std::optional<HttpResponse> ApiHandler::Admit(HttpRequest& request) {
  // Routed first, so that a refusal is counted under its route.
  router_->Match(request);
  return gate_.Check(request);
}

HttpResponse ApiHandler::Handle(HttpRequest& request) { return router_->Handle(request); }

void ApiHandler::Answered(const HttpRequest& request, const HttpResponse& response,
                          double seconds) {
  if (metrics_) {
    metrics_->CountRequest(router_->RouteName(request.route), request.method, response.status,
                           seconds);
  }
  const long long micros = static_cast<long long>(seconds * 1e6);
  const std::string method = Shown(request.method, 16);
  const std::string path = request.path.empty() ? "-" : Shown(request.path, 200);
  if (log_tenants_ && !request.tenant.empty()) {
    spdlog::info("{} \"{} {}\" {} {}us tenant={}", request.peer, method, path, response.status,
                 micros, request.tenant);
  } else {
    spdlog::info("{} \"{} {}\" {} {}us", request.peer, method, path, response.status, micros);
  }
}

}  // namespace sindyrl
