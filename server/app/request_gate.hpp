#pragma once
// The checks a request's head passes before its body is read (and before it is routed): a
// list of small functions, run in order, the first refusal answering. Authentication comes
// first, so that a client without a valid token learns no limit, route or session.

#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "auth/auth.hpp"
#include "http/http_message.hpp"
#include "metrics/metrics.hpp"

namespace sindyrl {

// nullopt lets the request through; an answer refuses it (the connection closes after it,
// since its body was not read).
using RequestCheck = std::function<std::optional<HttpResponse>(HttpRequest&)>;

class RequestGate {
 public:
  explicit RequestGate(std::vector<RequestCheck> checks) : checks_(std::move(checks)) {}
  // The first check's refusal, or nullopt when every check lets the request through.
  std::optional<HttpResponse> Check(HttpRequest& request) const;

 private:
  std::vector<RequestCheck> checks_;
};

// 401 without a valid bearer token (GET /healthz and the page's files, /ui..., excepted); sets
// request.tenant. A null `auth`: every request is the anonymous tenant's. `metrics` (may be null)
// counts failures.
RequestCheck AuthenticationCheck(std::shared_ptr<const Authenticator> auth, Metrics* metrics);
// 415 for a Content-Encoding other than identity: a compressed body could inflate past the
// size limit, which is checked on Content-Length.
RequestCheck ContentEncodingCheck();
// 415 for multipart/form-data: the API takes JSON bodies.
RequestCheck MultipartCheck();

// The daemon's gate: authentication, then the body's encoding and form.
RequestGate MakeRequestGate(std::shared_ptr<const Authenticator> auth, Metrics* metrics);

}  // namespace sindyrl
