// Eigen (through api.hpp) must come before httplib.h: <resolv.h> defines a macro `_res`.
#include "http_server.hpp"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <functional>
#include <regex>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

#include "api.hpp"
#include "core/error.hpp"
#include "json_body.hpp"
#include "session_registry.hpp"
#include "spdlog/spdlog.h"

#include <httplib.h>
#undef _res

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
    case ErrorCode::kInternal:
      return 500;
  }
  return 500;
}

// For errors httplib produces itself (bad request line, 413 from its own length check, ...).
const char* CodeOfStatus(int status) {
  switch (status) {
    case 404:
      return "not_found";
    case 405:
      return "method_not_allowed";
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

// Start time of the request this worker thread is serving, for the access log.
struct RequestClock {
  bool started = false;
  std::chrono::steady_clock::time_point start;
};
thread_local RequestClock t_clock;

// ---------------------------------------------------------------------------------------------
// Routes.

using RouteHandler = std::function<ApiResponse(const std::smatch&, const std::string& body)>;

struct Route {
  std::regex pattern;
  std::vector<std::pair<std::string, RouteHandler>> methods;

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
  explicit Impl(HttpServerOptions o) : options(std::move(o)), api(&registry) {}

  void Configure();
  void AddRoutes();
  void Dispatch(const httplib::Request& req, const std::string& body, httplib::Response& res);

  HttpServerOptions options;
  SessionRegistry registry;
  Api api;
  std::vector<Route> routes;
  httplib::Server server;
  std::atomic<bool> bound{false};
  std::atomic<bool> listening{false};
  std::atomic<bool> stop_requested{false};
};

void HttpServer::Impl::AddRoutes() {
  const auto body = [](const std::string& text, bool empty_is_object = false) {
    return ParseJsonBody(text, empty_is_object);
  };
  const std::string id = "/v1/sessions/([^/]+)";
  Api* a = &api;
  routes = {
      {std::regex("/healthz"), {{"GET", [a](auto&, auto&) { return a->Health(); }}}},
      {std::regex("/v1/version"), {{"GET", [a](auto&, auto&) { return a->Version(); }}}},
      {std::regex("/v1/sessions"),
       {{"GET", [a](auto&, auto&) { return a->ListSessions(); }},
        {"POST", [a, body](auto&, auto& text) { return a->CreateSession(body(text)); }}}},
      {std::regex(id),
       {{"GET", [a](auto& m, auto&) { return a->GetSession(m[1]); }},
        {"DELETE", [a](auto& m, auto&) { return a->DeleteSession(m[1]); }}}},
      {std::regex(id + "/transitions"),
       {{"POST", [a, body](auto& m, auto& text) { return a->AddTransitions(m[1], body(text)); }}}},
      {std::regex(id + "/refit"),
       {{"POST", [a, body](auto& m, auto& text) { return a->Refit(m[1], body(text, true)); }}}},
      {std::regex(id + "/model"), {{"GET", [a](auto& m, auto&) { return a->GetModel(m[1]); }}}},
      {std::regex(id + "/model/history"),
       {{"GET", [a](auto& m, auto&) { return a->GetModelHistory(m[1]); }}}},
      {std::regex(id + "/act"),
       {{"POST", [a, body](auto& m, auto& text) { return a->Act(m[1], body(text)); }}}},
      {std::regex(id + "/predict"),
       {{"POST", [a, body](auto& m, auto& text) { return a->Predict(m[1], body(text)); }}}},
      {std::regex(id + "/step"),
       {{"POST", [a, body](auto& m, auto& text) { return a->Step(m[1], body(text)); }}}},
  };
}

void HttpServer::Impl::Dispatch(const httplib::Request& req, const std::string& body,
                                httplib::Response& res) {
  try {
    const std::string method = req.method == "HEAD" ? "GET" : req.method;
    std::smatch match;
    for (const Route& route : routes) {
      if (!std::regex_match(req.path, match, route.pattern)) continue;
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
      ApiResponse r = (*handler)(match, body);
      res.status = r.status;
      for (const auto& [k, v] : r.headers) res.set_header(k, v);
      if (r.status != 204) res.set_content(Dump(r.body) + "\n", "application/json");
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
  const int threads = options.threads;
  server.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  server.set_tcp_nodelay(true);
  // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, with which a second daemon on the
  // same port would bind silently and share the traffic.
  server.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  server.set_keep_alive_timeout(options.keep_alive_timeout_seconds);
  server.set_keep_alive_max_count(1000);
  server.set_read_timeout(5);
  server.set_write_timeout(5);
  // Backstop only: the pre-routing handler answers oversized bodies first, with a message.
  server.set_payload_max_length(options.max_body_bytes);

  const size_t max_body = options.max_body_bytes;
  // Runs after the headers are read and before the body is: refuse what httplib's length
  // check cannot bound (a chunked or compressed body is inflated past Content-Length).
  server.set_pre_routing_handler([this, max_body](const httplib::Request& req,
                                                  httplib::Response& res) {
    t_clock = RequestClock{true, std::chrono::steady_clock::now()};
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
  server.set_error_handler([](const httplib::Request&, httplib::Response& res) {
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
  server.set_logger([](const httplib::Request& req, const httplib::Response& res) {
    long long micros = 0;
    if (t_clock.started) {
      micros = std::chrono::duration_cast<std::chrono::microseconds>(
                   std::chrono::steady_clock::now() - t_clock.start)
                   .count();
    }
    t_clock.started = false;
    spdlog::info("{} \"{} {}\" {} {}us", req.remote_addr, Printable(req.method),
                 Printable(req.path), res.status, micros);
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
