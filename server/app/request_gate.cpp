#include "app/request_gate.hpp"

#include <string>

#include "registry/session_registry.hpp"
#include "ui/ui_assets.hpp"

namespace sindyrl {
namespace {

// A refusal: the body was not read, so what follows the head must not be read as the next
// request.
HttpResponse Refuse(int status, const char* code, const std::string& message) {
  HttpResponse r = ErrorResponse(status, code, message);
  r.close = true;
  return r;
}

std::string Lower(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

}  // namespace

std::optional<HttpResponse> RequestGate::Check(HttpRequest& request) const {
  for (const RequestCheck& check : checks_) {
    if (std::optional<HttpResponse> refusal = check(request)) return refusal;
  }
  return std::nullopt;
}

RequestCheck AuthenticationCheck(std::shared_ptr<const Authenticator> auth, Metrics* metrics) {
  return [auth = std::move(auth), metrics](HttpRequest& request) -> std::optional<HttpResponse> {
    if (!auth) {
      request.tenant = kAnonymousTenant;
      return std::nullopt;
    }
    if (request.path == "/healthz") return std::nullopt;  // no tenant: it touches no session
    // The page's files hold nothing of a tenant's; the page asks for the token itself.
    if (IsUiPath(request.path)) return std::nullopt;
    const size_t given = request.HeaderCount("authorization");
    if (given == 1) {
      if (auto tenant = auth->Authenticate(*request.Header("authorization"))) {
        request.tenant = std::move(*tenant);
        return std::nullopt;
      }
    }
    const bool missing = given == 0;
    if (metrics) metrics->CountAuthFailure(missing);
    HttpResponse r =
        Refuse(401, "unauthorized",
               missing     ? "this daemon requires a bearer token: send Authorization: Bearer TOKEN"
               : given > 1 ? "the request carries more than one Authorization header; send one"
                           : "the Authorization header does not carry a valid bearer token");
    // RFC 6750 §3: the scheme, and error="invalid_token" when one was sent.
    r.headers.emplace_back("WWW-Authenticate",
                           missing ? "Bearer realm=\"sindyrld\""
                                   : "Bearer realm=\"sindyrld\", error=\"invalid_token\"");
    return r;
  };
}

RequestCheck ContentEncodingCheck() {
  return [](HttpRequest& request) -> std::optional<HttpResponse> {
    const std::optional<std::string> encoding = request.Header("content-encoding");
    if (!encoding || Lower(*encoding) == "identity") return std::nullopt;
    return Refuse(
        415, "unsupported_media_type",
        "Content-Encoding '" + Shown(*encoding) + "' is not accepted; send the body uncompressed");
  };
}

RequestCheck MultipartCheck() {
  return [](HttpRequest& request) -> std::optional<HttpResponse> {
    const std::optional<std::string> type = request.Header("content-type");
    if (!type || Lower(*type).rfind("multipart/form-data", 0) != 0) return std::nullopt;
    return Refuse(415, "unsupported_media_type",
                  "multipart/form-data bodies are not accepted; send the JSON as the body");
  };
}

RequestGate MakeRequestGate(std::shared_ptr<const Authenticator> auth, Metrics* metrics) {
  return RequestGate(
      {AuthenticationCheck(std::move(auth), metrics), ContentEncodingCheck(), MultipartCheck()});
}

}  // namespace sindyrl
