#pragma once
// The client's only transport: JSON over HTTP/1.1 to a sindyrld, one keep-alive connection per
// HttpClient with TCP_NODELAY (without it Nagle and delayed ACKs cost ~60 ms per request on a
// keep-alive connection; with it ~0.1 ms). Not thread-safe: one per thread.

#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace sindyrl {

// A daemon's error answer ({"error": {"code", "message"}}) or a transport failure (status 0,
// code "unavailable").
class ApiError : public std::runtime_error {
 public:
  ApiError(int status, std::string code, const std::string& message)
      : std::runtime_error(message), status_(status), code_(std::move(code)) {}
  int status() const { return status_; }
  const std::string& code() const { return code_; }

 private:
  int status_;
  std::string code_;
};

class HttpClient {
 public:
  // base_url: "http://host:port" (a trailing slash is fine). Throws std::invalid_argument for
  // anything else. Sends `Authorization: Bearer $SINDYRL_TOKEN` when that variable is set.
  explicit HttpClient(const std::string& base_url);
  ~HttpClient();
  HttpClient(const HttpClient&) = delete;
  HttpClient& operator=(const HttpClient&) = delete;

  const std::string& base_url() const { return base_url_; }
  void set_token(const std::string& token) { token_ = token; }

  // Each returns the parsed body (null for 204) or throws ApiError, whose message starts with
  // the method and path ("POST /v1/sessions: ...").
  nlohmann::json Get(const std::string& path);
  nlohmann::json Post(const std::string& path, const nlohmann::json& body);
  nlohmann::json Delete(const std::string& path);

 private:
  struct Impl;
  std::string base_url_;
  std::string token_;
  std::unique_ptr<Impl> impl_;
};

// Throws std::invalid_argument unless url is http://HOST:PORT[/].
void CheckServerUrl(const std::string& url);

}  // namespace sindyrl
