#include "http_client.hpp"

// httplib.h stays in this one translation unit (its <resolv.h> `_res` macro breaks Eigen).
#include <httplib.h>

#include <cstdlib>
#include <regex>

namespace sindyrl {

using nlohmann::json;

namespace {

std::string Describe(httplib::Error e) {
  switch (e) {
    case httplib::Error::Connection:
      return "cannot connect";
    case httplib::Error::Read:
      return "connection closed while reading the answer";
    case httplib::Error::Write:
      return "connection closed while sending the request";
    case httplib::Error::ConnectionTimeout:
      return "connection timed out";
    default:
      return httplib::to_string(e);
  }
}

}  // namespace

void CheckServerUrl(const std::string& url) {
  static const std::regex kUrl(R"(^http://[A-Za-z0-9.\-\[\]:]+:[0-9]{1,5}/?$)");
  if (!std::regex_match(url, kUrl)) {
    throw std::invalid_argument("--server: expected http://HOST:PORT, got '" + url + "'");
  }
}

struct HttpClient::Impl {
  explicit Impl(const std::string& url) : client(url) {
    client.set_tcp_nodelay(true);
    client.set_keep_alive(true);
    client.set_connection_timeout(5, 0);
    // A refit or a large plan may take a while; a stuck daemon should still surface.
    client.set_read_timeout(120, 0);
    client.set_write_timeout(30, 0);
  }
  httplib::Client client;
};

HttpClient::HttpClient(const std::string& base_url) {
  CheckServerUrl(base_url);
  base_url_ = base_url;
  if (base_url_.back() == '/') base_url_.pop_back();
  impl_ = std::make_unique<Impl>(base_url_);
  // A daemon started with --tokens wants a Bearer token; the environment keeps it out of argv
  // (and so out of ps and shell history).
  if (const char* token = std::getenv("SINDYRL_TOKEN"); token && *token) token_ = token;
}

HttpClient::~HttpClient() = default;

namespace {

json Decode(const std::string& what, const httplib::Result& res) {
  if (!res) {
    throw ApiError(0, "unavailable", what + ": " + Describe(res.error()));
  }
  const int status = res->status;
  json body = nullptr;
  if (!res->body.empty()) {
    body = json::parse(res->body, nullptr, false);
    if (body.is_discarded()) {
      throw ApiError(status, "invalid_response",
                     what + ": status " + std::to_string(status) + " with a body that is not JSON");
    }
  }
  if (status >= 400) {
    std::string code = "unknown", message = "status " + std::to_string(status);
    if (body.is_object() && body.contains("error") && body["error"].is_object()) {
      const json& e = body["error"];
      if (e.contains("code") && e["code"].is_string()) code = e["code"];
      if (e.contains("message") && e["message"].is_string()) message = e["message"];
    }
    throw ApiError(status, code, what + ": " + message + " (" + code + ")");
  }
  return body;
}

}  // namespace

json HttpClient::Get(const std::string& path) {
  httplib::Headers headers;
  if (!token_.empty()) headers.emplace("Authorization", "Bearer " + token_);
  return Decode("GET " + path, impl_->client.Get(path, headers));
}

json HttpClient::Post(const std::string& path, const json& body) {
  httplib::Headers headers;
  if (!token_.empty()) headers.emplace("Authorization", "Bearer " + token_);
  return Decode("POST " + path, impl_->client.Post(path, headers, body.dump(), "application/json"));
}

json HttpClient::Delete(const std::string& path) {
  httplib::Headers headers;
  if (!token_.empty()) headers.emplace("Authorization", "Bearer " + token_);
  return Decode("DELETE " + path, impl_->client.Delete(path, headers));
}

}  // namespace sindyrl
