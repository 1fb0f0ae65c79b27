#include "http_client.hpp"

// httplib.h stays in this one translation unit (its <resolv.h> `_res` macro breaks Eigen).
#include <httplib.h>

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <regex>

namespace sindyrl {

using nlohmann::json;

namespace {

constexpr int kConnectTimeoutSeconds = 5;

// httplib reports a failed connect without its errno, so this tries once more, the same way
// (non-blocking connect, a deadline), only to name the reason: "Connection refused", an
// unknown host, no answer.
std::string ConnectFailureReason(const std::string& base_url) {
  // base_url is http://HOST:PORT (checked), HOST possibly a bracketed IPv6 literal.
  std::string hostport = base_url.substr(std::strlen("http://"));
  const size_t colon = hostport.rfind(':');
  std::string host = hostport.substr(0, colon);
  const std::string port = hostport.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (const int rc = ::getaddrinfo(host.c_str(), port.c_str(), &hints, &found); rc != 0) {
    return std::string("cannot resolve '") + host + "': " + ::gai_strerror(rc);
  }
  std::string reason = "no address to connect to";
  for (addrinfo* a = found; a; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) {
      reason = std::strerror(errno);
      continue;
    }
    int err = 0;
    if (::connect(fd, a->ai_addr, a->ai_addrlen) != 0) {
      err = errno;
      if (err == EINPROGRESS) {
        pollfd p{fd, POLLOUT, 0};
        if (::poll(&p, 1, kConnectTimeoutSeconds * 1000) == 0) {
          err = ETIMEDOUT;
        } else {
          socklen_t len = sizeof err;
          ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
        }
      }
    }
    ::close(fd);
    if (err == 0) {
      ::freeaddrinfo(found);
      return "the connection failed, and a second attempt connected (a daemon starting or "
             "overloaded?)";
    }
    reason = err == ETIMEDOUT ? "no answer within " + std::to_string(kConnectTimeoutSeconds) + " s"
                              : std::string(std::strerror(err));
  }
  ::freeaddrinfo(found);
  return reason;
}

std::string Describe(httplib::Error e, const std::string& base_url) {
  switch (e) {
    case httplib::Error::Connection:
    case httplib::Error::ConnectionTimeout:
      return "cannot connect to " + base_url + ": " + ConnectFailureReason(base_url);
    case httplib::Error::Read:
      return "connection closed while reading the answer";
    case httplib::Error::Write:
      return "connection closed while sending the request";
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
    client.set_connection_timeout(kConnectTimeoutSeconds, 0);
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

json Decode(const std::string& what, const httplib::Result& res, const std::string& base_url) {
  if (!res) {
    throw ApiError(0, "unavailable", what + ": " + Describe(res.error(), base_url));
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
  return Decode("GET " + path, impl_->client.Get(path, headers), base_url_);
}

json HttpClient::Post(const std::string& path, const json& body) {
  httplib::Headers headers;
  if (!token_.empty()) headers.emplace("Authorization", "Bearer " + token_);
  return Decode("POST " + path, impl_->client.Post(path, headers, body.dump(), "application/json"),
                base_url_);
}

json HttpClient::Delete(const std::string& path) {
  httplib::Headers headers;
  if (!token_.empty()) headers.emplace("Authorization", "Bearer " + token_);
  return Decode("DELETE " + path, impl_->client.Delete(path, headers), base_url_);
}

}  // namespace sindyrl
