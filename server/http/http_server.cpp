// Eigen (through api.hpp) must come before httplib.h: <resolv.h> defines a macro `_res`.
#include "http/http_server.hpp"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <functional>
#include <regex>
#include <semaphore>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

#include "api/api.hpp"
#include "codec/json_body.hpp"
#include "core/error.hpp"
#include "metrics/metrics.hpp"
#include "registry/session_registry.hpp"
#include "spdlog/spdlog.h"

#include "http/http_connections.hpp"  // httplib.h

namespace sindyrl {
namespace {

using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// Errors: the one place that maps failures to statuses and the contract's error body.

int StatusOf(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return 400;
    case ErrorCode::kNotFound:
      return 404;
    case ErrorCode::kNotReady:
      return 409;
    case ErrorCode::kResourceExhausted:
      return 429;
    case ErrorCode::kStorageUnavailable:
      return 507;
    case ErrorCode::kInternal:
      return 500;
  }
  return 500;
}

// For errors httplib produces itself (bad request line, 413 from its own length check, ...).
const char* CodeOfStatus(int status) {
  switch (status) {
    case 401:
      return "unauthorized";
    case 404:
      return "not_found";
    case 405:
      return "method_not_allowed";
    case 408:
      return "request_timeout";
    case 409:
      return "not_ready";
    case 411:
      return "length_required";
    case 413:
      return "payload_too_large";
    case 415:
      return "unsupported_media_type";
    case 429:
      return "resource_exhausted";
    case 503:
      return "unavailable";
    default:
      return status >= 500 ? "internal" : "invalid_argument";
  }
}

constexpr const char* kInternalMessage = "internal error; the daemon logged the details";

std::string Dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

void SetError(httplib::Response& res, int status, const std::string& code,
              const std::string& message) {
  res.status = status;
  res.set_content(Dump({{"error", {{"code", code}, {"message", message}}}}) + "\n",
                  "application/json");
}

// A request refused before its body is read: the unread body must not be parsed as the next
// request, so the connection closes after the answer.
httplib::Server::HandlerResponse Refuse(httplib::Response& res, int status, const char* code,
                                        const std::string& message) {
  SetError(res, status, code, message);
  res.set_header("Connection", "close");
  return httplib::Server::HandlerResponse::Handled;
}

// Control characters out of logged paths (a client chooses them).
std::string Printable(const std::string& s) {
  std::string out = s.substr(0, 200);
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  }
  return out;
}

// The request this thread is serving (one thread per connection): set by the pre-routing
// handler, read by Dispatch, the access log and the metrics.
struct RequestState {
  bool started = false;
  std::chrono::steady_clock::time_point start;
  int route = -1;      // index into routes, -1: no route matches the path
  std::string tenant;  // authenticated (or kAnonymousTenant); empty before authentication
};
thread_local RequestState t_request;
// The request Dispatch routes on this thread, for the handlers that read its query string.
thread_local const httplib::Request* t_http_request = nullptr;

// ---------------------------------------------------------------------------------------------
// Routes.

// (tenant, path match, body): the tenant is the authenticated one, never a client's claim.
using RouteHandler = std::function<ApiResponse(const std::string& tenant, const std::smatch&,
                                               const std::string& body)>;

struct Route {
  // The pattern as the metrics name it, "{id}" for a session id; the regex is built from it.
  std::string name;
  std::vector<std::pair<std::string, RouteHandler>> methods;
  std::regex pattern = std::regex(std::regex_replace(name, std::regex("\\{id\\}"), "([^/]+)"));

  const RouteHandler* Find(const std::string& method) const {
    for (const auto& [m, h] : methods) {
      if (m == method) return &h;
    }
    return nullptr;
  }
  std::string Allow() const {
    std::string allow;
    for (const auto& [m, h] : methods) {
      allow += (allow.empty() ? "" : ", ") + m;
      if (m == "GET") allow += ", HEAD";
    }
    return allow;
  }
};

}  // namespace

struct HttpServer::Impl {
  explicit Impl(HttpServerOptions o)
      : options(std::move(o)),
        registry(options.registry),
        api(&registry, &metrics, options.limits),
        slots(std::max(1, options.threads)),
        server(ConnectionOptions{options.max_connections,
                                 static_cast<double>(options.read_timeout_seconds),
                                 static_cast<double>(options.keep_alive_timeout_seconds),
                                 static_cast<double>(options.write_timeout_seconds), 1000},
               &metrics.connections()) {}

  void Configure();
  void AddRoutes();
  void Dispatch(const httplib::Request& req, const std::string& body, httplib::Response& res);
  // The route whose pattern matches `path`, or -1.
  int FindRoute(const std::string& path) const;
  // Authenticates `req` into t_request.tenant; false (and the 401 in res) when it fails.
  bool Authenticate(const httplib::Request& req, httplib::Response& res);

  HttpServerOptions options;
  Metrics metrics;
  SessionRegistry registry;
  Api api;
  std::vector<Route> routes;
  // Requests handled at once (--threads): connections have threads of their own, so an idle
  // or slow client holds a connection, not one of these.
  std::counting_semaphore<> slots;
  GuardedServer server;
  std::atomic<bool> bound{false};
  std::atomic<bool> listening{false};
  std::atomic<bool> stop_requested{false};
};

void HttpServer::Impl::AddRoutes() {
  const auto body = [](const std::string& text, bool empty_is_object = false) {
    return ParseJsonBody(text, empty_is_object);
  };
  Api* a = &api;
  Metrics* stats = &metrics;
  SessionRegistry* reg = &registry;
  routes = {
      {"/healthz", {{"GET", [a](auto&, auto&, auto&) { return a->Health(); }}}},
      {"/metrics",
       {{"GET",
         [stats, reg](auto&, auto&, auto&) {
           ApiResponse r;
           r.text = stats->Render(*reg);
           r.content_type = "text/plain; version=0.0.4; charset=utf-8";
           return r;
         }}}},
      {"/v1/version", {{"GET", [a](auto&, auto&, auto&) { return a->Version(); }}}},
      {"/v1/sessions",
       {{"GET", [a](auto& t, auto&, auto&) { return a->ListSessions(t); }},
        {"POST",
         [a, body](auto& t, auto&, auto& text) { return a->CreateSession(t, body(text)); }}}},
      {"/v1/sessions/{id}",
       {{"GET", [a](auto& t, auto& m, auto&) { return a->GetSession(t, m[1]); }},
        {"DELETE", [a](auto& t, auto& m, auto&) { return a->DeleteSession(t, m[1]); }}}},
      {"/v1/sessions/{id}/transitions",
       {{"GET",
         [a](auto& t, auto& m, auto&) {
           const auto& params = t_http_request->params;
           return a->GetTransitions(
               t, m[1], std::multimap<std::string, std::string>(params.begin(), params.end()));
         }},
        {"POST", [a, body](auto& t, auto& m,
                           auto& text) { return a->AddTransitions(t, m[1], body(text)); }}}},
      {"/v1/sessions/{id}/refit",
       {{"POST",
         [a, body](auto& t, auto& m, auto& text) { return a->Refit(t, m[1], body(text, true)); }}}},
      {"/v1/sessions/{id}/model",
       {{"GET", [a](auto& t, auto& m, auto&) { return a->GetModel(t, m[1]); }}}},
      {"/v1/sessions/{id}/model/history",
       {{"GET", [a](auto& t, auto& m, auto&) { return a->GetModelHistory(t, m[1]); }}}},
      {"/v1/sessions/{id}/act",
       {{"POST", [a, body](auto& t, auto& m, auto& text) { return a->Act(t, m[1], body(text)); }}}},
      {"/v1/sessions/{id}/predict",
       {{"POST",
         [a, body](auto& t, auto& m, auto& text) { return a->Predict(t, m[1], body(text)); }}}},
      {"/v1/sessions/{id}/step",
       {{"POST",
         [a, body](auto& t, auto& m, auto& text) { return a->Step(t, m[1], body(text)); }}}},
  };
}

int HttpServer::Impl::FindRoute(const std::string& path) const {
  for (size_t i = 0; i < routes.size(); ++i) {
    if (std::regex_match(path, routes[i].pattern)) return static_cast<int>(i);
  }
  return -1;
}

bool HttpServer::Impl::Authenticate(const httplib::Request& req, httplib::Response& res) {
  if (!options.auth) {
    t_request.tenant = kAnonymousTenant;
    return true;
  }
  if (req.path == "/healthz") return true;  // tenant stays empty: it touches no session
  const bool missing = !req.has_header("Authorization");
  if (!missing) {
    if (auto tenant = options.auth->Authenticate(req.get_header_value("Authorization"))) {
      t_request.tenant = std::move(*tenant);
      return true;
    }
  }
  metrics.CountAuthFailure(missing);
  // RFC 6750 §3: the scheme, and error="invalid_token" when one was sent.
  Refuse(res, 401, "unauthorized",
         missing ? "this daemon requires a bearer token: send Authorization: Bearer TOKEN"
                 : "the Authorization header does not carry a valid bearer token");
  res.set_header("WWW-Authenticate", missing
                                         ? "Bearer realm=\"sindyrld\""
                                         : "Bearer realm=\"sindyrld\", error=\"invalid_token\"");
  return false;
}

void HttpServer::Impl::Dispatch(const httplib::Request& req, const std::string& body,
                                httplib::Response& res) {
  t_http_request = &req;
  try {
    const std::string method = req.method == "HEAD" ? "GET" : req.method;
    std::smatch match;
    if (t_request.route >= 0) {
      const Route& route = routes[static_cast<size_t>(t_request.route)];
      std::regex_match(req.path, match, route.pattern);
      if (method == "OPTIONS") {
        res.status = 204;
        res.set_header("Allow", route.Allow() + ", OPTIONS");
        return;
      }
      const RouteHandler* handler = route.Find(method);
      if (!handler) {
        res.set_header("Allow", route.Allow());
        SetError(
            res, 405, "method_not_allowed",
            req.method + " is not allowed on " + Printable(req.path) + "; use " + route.Allow());
        return;
      }
      ApiResponse r;
      if (route.name.rfind("/v1/sessions", 0) == 0) {
        // Session work waits for a request slot; health, version and metrics never do.
        slots.acquire();
        struct Release {
          std::counting_semaphore<>* s;
          ~Release() { s->release(); }
        } release{&slots};
        r = (*handler)(t_request.tenant, match, body);
      } else {
        r = (*handler)(t_request.tenant, match, body);
      }
      res.status = r.status;
      for (const auto& [k, v] : r.headers) res.set_header(k, v);
      if (!r.content_type.empty()) {
        res.set_content(r.text, r.content_type.c_str());
      } else if (r.status != 204) {
        res.set_content(Dump(r.body) + "\n", "application/json");
      }
      return;
    }
    SetError(res, 404, "not_found", "no route " + req.method + " " + Printable(req.path));
  } catch (const InvalidJson& e) {
    SetError(res, 400, "invalid_json", e.what());
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kInternal) {
      spdlog::error("{} {}: internal error: {}", req.method, Printable(req.path), e.what());
      SetError(res, 500, "internal", kInternalMessage);
    } else {
      SetError(res, StatusOf(e.code()), ErrorCodeName(e.code()), e.what());
    }
  } catch (const std::bad_alloc&) {
    spdlog::error("{} {}: out of memory", req.method, Printable(req.path));
    SetError(res, 500, "internal", kInternalMessage);
  } catch (const std::exception& e) {
    spdlog::error("{} {}: unexpected exception: {}", req.method, Printable(req.path), e.what());
    SetError(res, 500, "internal", kInternalMessage);
  }
}

void HttpServer::Impl::Configure() {
  AddRoutes();
  // GuardedServer brings its own task queue (a thread per connection, capped) and timeouts.
  server.set_tcp_nodelay(true);
  // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, with which a second daemon on the
  // same port would bind silently and share the traffic.
  server.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  // httplib's own per-call timeouts only cover what GuardedServer does not replace.
  server.set_read_timeout(options.read_timeout_seconds);
  server.set_write_timeout(options.write_timeout_seconds);
  // Backstop only: the pre-routing handler answers oversized bodies first, with a message.
  server.set_payload_max_length(options.max_body_bytes);

  const size_t max_body = options.max_body_bytes;
  // Runs after the headers are read and before the body is: refuse what httplib's length
  // check cannot bound (a chunked or compressed body is inflated past Content-Length).
  server.set_pre_routing_handler([this, max_body](const httplib::Request& req,
                                                  httplib::Response& res) {
    t_request = RequestState{true, std::chrono::steady_clock::now(), FindRoute(req.path), {}};
    // First, so nothing (not even a limit) is told to a client without a valid token.
    if (!Authenticate(req, res)) return httplib::Server::HandlerResponse::Handled;
    if (req.has_header("Transfer-Encoding")) {
      return Refuse(res, 411, "length_required",
                    "Transfer-Encoding '" + Printable(req.get_header_value("Transfer-Encoding")) +
                        "' is not accepted; send the body with a Content-Length");
    }
    if (req.has_header("Content-Encoding")) {
      const std::string enc = req.get_header_value("Content-Encoding");
      if (enc != "identity") {
        return Refuse(res, 415, "unsupported_media_type",
                      "Content-Encoding '" + Printable(enc) +
                          "' is not accepted; send the body uncompressed");
      }
    }
    if (req.is_multipart_form_data()) {
      return Refuse(res, 415, "unsupported_media_type",
                    "multipart/form-data bodies are not accepted; send the JSON as the body");
    }
    if (req.has_header("Content-Length")) {
      const std::string text = req.get_header_value("Content-Length");
      const bool digits = !text.empty() && text.size() <= 19 &&
                          text.find_first_not_of("0123456789") == std::string::npos;
      if (!digits) {
        return Refuse(res, 400, "invalid_argument",
                      "the Content-Length header is not a byte count");
      }
      const unsigned long long length = std::stoull(text);
      if (length > max_body) {
        return Refuse(res, 413, "payload_too_large",
                      "the body has " + text + " bytes; this daemon accepts at most " +
                          std::to_string(max_body) + " (--max-body-bytes)");
      }
    }
    if (req.has_header("Content-Length") && req.get_header_value("Content-Length") != "0" &&
        (req.method == "GET" || req.method == "HEAD" || req.method == "OPTIONS")) {
      // httplib does not read a body here: answer, and close rather than read what follows
      // the headers as the next request.
      Dispatch(req, std::string(), res);
      res.set_header("Connection", "close");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!req.has_header("Content-Length") &&
        (req.method == "POST" || req.method == "PUT" || req.method == "PATCH")) {
      // No length and not chunked means no body (RFC 9112 §6.3), but httplib would wait for
      // the peer to close: answer now, as for an empty body.
      Dispatch(req, std::string(), res);
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  const auto dispatch = [this](const httplib::Request& req, httplib::Response& res) {
    Dispatch(req, std::string(), res);
  };
  // Bodies are read through a content reader: httplib would otherwise parse a body sent as
  // application/x-www-form-urlencoded (curl -d's default) and refuse one over 8 KiB with 413.
  // The reader still enforces set_payload_max_length.
  const auto dispatch_with_body = [this](const httplib::Request& req, httplib::Response& res,
                                         const httplib::ContentReader& reader) {
    std::string body;
    const bool read = reader([&body](const char* data, size_t length) {
      body.append(data, length);
      return true;
    });
    if (!read) {
      SetError(res, 400, "invalid_argument", "the request body could not be read in full");
      res.set_header("Connection", "close");
      return;
    }
    Dispatch(req, body, res);
  };
  // One catch-all per method: Dispatch routes, so a known path with the wrong method gets
  // 405 with Allow instead of httplib's bare 404/400.
  server.Get(".*", dispatch);
  server.Post(".*", dispatch_with_body);
  server.Put(".*", dispatch_with_body);
  server.Patch(".*", dispatch_with_body);
  server.Delete(".*", dispatch_with_body);
  server.Options(".*", dispatch);

  // Errors httplib answers itself (malformed request, its own 413, ...) get the JSON shape.
  server.set_error_handler([this](const httplib::Request&, httplib::Response& res) {
    if (GuardedServer::RequestTimedOut()) {
      // What httplib or the body reader answers to a request cut off by its deadline.
      SetError(res, 408, "request_timeout",
               "the request did not arrive whole within " +
                   std::to_string(options.read_timeout_seconds) + " s (--read-timeout)");
      res.set_header("Connection", "close");
      return;
    }
    if (res.body.empty() && res.status >= 400) {
      SetError(res, res.status, CodeOfStatus(res.status),
               "the request could not be handled (HTTP " + std::to_string(res.status) + ")");
    }
  });
  // A safety net: Dispatch catches everything; nothing of e.what() reaches the client.
  server.set_exception_handler(
      [](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
        std::string what = "unknown exception";
        try {
          if (ep) std::rethrow_exception(ep);
        } catch (const std::exception& e) {
          what = e.what();
        } catch (...) {
        }
        spdlog::error("{} {}: exception escaped the handler: {}", req.method, Printable(req.path),
                      what);
        SetError(res, 500, "internal", kInternalMessage);
      });
  // Never logs headers: the Authorization header carries a secret.
  server.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    long long micros = 0;
    const RequestState& r = t_request;
    if (r.started) {
      micros = std::chrono::duration_cast<std::chrono::microseconds>(
                   std::chrono::steady_clock::now() - r.start)
                   .count();
    }
    const std::string route =
        r.started && r.route >= 0 ? routes[static_cast<size_t>(r.route)].name : "unmatched";
    metrics.CountRequest(route, req.method, res.status, static_cast<double>(micros) * 1e-6);
    if (r.tenant.empty() || !options.auth) {
      spdlog::info("{} \"{} {}\" {} {}us", req.remote_addr, Printable(req.method),
                   Printable(req.path), res.status, micros);
    } else {
      spdlog::info("{} \"{} {}\" {} {}us tenant={}", req.remote_addr, Printable(req.method),
                   Printable(req.path), res.status, micros, r.tenant);
    }
    t_request = RequestState{};
  });
}

HttpServer::HttpServer(HttpServerOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {
  impl_->Configure();
}

HttpServer::~HttpServer() { Stop(); }

int HttpServer::Bind() {
  const HttpServerOptions& o = impl_->options;
  errno = 0;
  int port = o.port;
  bool ok = false;
  if (o.port == 0) {
    port = impl_->server.bind_to_any_port(o.host);
    ok = port > 0;
  } else {
    ok = impl_->server.bind_to_port(o.host, o.port);
  }
  if (!ok) {
    const int err = errno;
    throw std::runtime_error("cannot bind " + o.host + ":" + std::to_string(o.port) +
                             (err ? std::string(": ") + std::strerror(err) : std::string()));
  }
  impl_->bound = true;
  if (!impl_->server.SetListenBacklog(std::max(128, o.max_connections))) {
    spdlog::warn("could not raise the listen backlog: {}", std::strerror(errno));
  }
  return port;
}

bool HttpServer::Listen() {
  if (!impl_->bound) return false;
  impl_->listening = true;
  // Checked after `listening` is set, so a concurrent Stop() either is seen here or sees us.
  if (impl_->stop_requested) {
    impl_->listening = false;
    return true;
  }
  const bool ok = impl_->server.listen_after_bind();
  impl_->listening = false;
  return ok || impl_->stop_requested;
}

void HttpServer::Stop() {
  impl_->stop_requested = true;
  // httplib's stop() is a no-op until the accept loop runs: wait for it to start.
  while (impl_->listening && !impl_->server.is_running()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  impl_->server.stop();
}

SessionRegistry& HttpServer::registry() { return impl_->registry; }

}  // namespace sindyrl
