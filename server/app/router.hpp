#pragma once
// The daemon's one route table: path patterns and methods → Api calls, and the one mapping
// of failures to the contract's statuses and {"error": {"code", "message"}} bodies. Shared by
// the connection server (through ApiHandler) and the fuzz harness; no sockets here.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "api/api.hpp"
#include "core/error.hpp"
#include "events/event_streams.hpp"
#include "http/http_message.hpp"
#include "metrics/metrics.hpp"
#include "registry/session_registry.hpp"

namespace sindyrl {

// The status of each core error code (its contract name is ErrorCodeName): one table, one
// line per code. A code missing here is answered 500.
int HttpStatusOf(ErrorCode code);

// Session work is not gated here: its plans and fits take turns in the sessions'
// ComputeScheduler, after each session's own lock (session/compute_scheduler.hpp).
struct RouterOptions {
  EventStreamOptions events;  // GET .../events
  Issue Validate() const;     // the first field that is wrong ("events.max_streams"), or nothing
};

// A query parameter a route's method takes: its name and the kind of its value.
struct QueryParam {
  enum class Kind { kBoolean, kInteger, kChoice };
  std::string name;
  Kind kind = Kind::kBoolean;
  int64_t lo = 0, hi = 0;            // kInteger: the values allowed
  std::vector<std::string> choices;  // kChoice: the values allowed

  static QueryParam Boolean(std::string name) {
    return {std::move(name), Kind::kBoolean, 0, 0, {}};
  }
  static QueryParam Integer(std::string name, int64_t lo, int64_t hi) {
    return {std::move(name), Kind::kInteger, lo, hi, {}};
  }
  static QueryParam Choice(std::string name, std::vector<std::string> choices) {
    return {std::move(name), Kind::kChoice, 0, 0, std::move(choices)};
  }
};

// A request's query once the router has checked it against the method's declaration: each
// parameter at most once, of its kind. Absent parameters are nullopt.
class QueryValues {
 public:
  // Throws Error(kInvalidArgument) naming the first parameter that is not declared, given more
  // than once or malformed.
  QueryValues(const std::vector<QueryParam>& declared,
              const std::multimap<std::string, std::string>& query);
  std::optional<bool> Boolean(std::string_view name) const;
  std::optional<int64_t> Integer(std::string_view name) const;
  std::optional<std::string> Choice(std::string_view name) const;

 private:
  std::map<std::string, int64_t, std::less<>> values_;  // a boolean as 0 or 1
  std::map<std::string, std::string, std::less<>> choices_;
};

// What a route's handler is given: the authenticated tenant, the {id} segment, the checked
// query and the body, all from the request (nothing from thread-locals).
struct RouteCall {
  const std::string& tenant;
  const std::string& id;  // decoded; empty for routes without {id}
  const QueryValues& query;
  const std::string& body;
  const HttpRequest& request;  // the rest (headers) for the routes that read it
};
using RouteHandler = std::function<ApiResponse(const RouteCall&)>;
// A route that answers HTTP itself: a streamed answer, the page's files.
using HttpRouteHandler = std::function<HttpResponse(const RouteCall&)>;

// One method of a route: its handler and the query parameters it takes (none by default).
template <typename Handler>
struct RouteMethod {
  RouteMethod(std::string method, Handler handler, std::vector<QueryParam> query = {})
      : method(std::move(method)), handler(std::move(handler)), query(std::move(query)) {}
  std::string method;
  Handler handler;
  std::vector<QueryParam> query;
};

class Router {
 public:
  // `metrics` and `registry` feed GET /metrics. None is owned; all outlive the router.
  Router(Api* api, const Metrics* metrics, const SessionRegistry* registry,
         RouterOptions options = {});

  // Sets request.route to the route whose pattern matches its path, or -1.
  void Match(HttpRequest& request) const;
  // The answer to a request Match() has seen: 404 for no route, 204 with Allow for OPTIONS,
  // 405 with Allow for a method the route does not serve, else the Api's answer; every
  // failure becomes the contract's error body (500 with a fixed message, and a log line, for
  // a bug). Never throws. HEAD is answered as GET (the connection drops the body).
  HttpResponse Handle(const HttpRequest& request);

  // The route's pattern, as the metrics name it ("/v1/sessions/{id}/act"); "unmatched" for -1.
  const std::string& RouteName(int route) const;
  // The request's decoded {id} segment; empty when its route has none.
  std::string SessionId(const HttpRequest& request) const;
  // The methods a route serves ("GET, HEAD, POST"), as the Allow header lists them.
  std::string Allow(int route) const;
  // Whether route `route` serves `method` (HEAD where GET).
  bool Serves(int route, std::string_view method) const;
  // The event streams open now (GET .../events), for metrics and tests.
  const EventStreams& events() const { return events_; }
  // The route table, for tests that sweep every route: how many, and the query parameters
  // route `route` takes with `method` (empty when it serves no such method).
  int route_count() const { return static_cast<int>(routes_.size()); }
  std::vector<QueryParam> QueryParams(int route, std::string_view method) const;

 private:
  struct Route {
    std::string name;                   // "/v1/sessions/{id}/act"
    std::vector<std::string> segments;  // {"v1", "sessions", "{id}", "act"}
    int id_segment = -1;                // index of "{id}" in segments, -1: none
    std::vector<RouteMethod<HttpRouteHandler>> methods;
  };
  void Add(std::string name, std::vector<RouteMethod<RouteHandler>> methods);
  void AddHttp(std::string name, std::vector<RouteMethod<HttpRouteHandler>> methods);
  const RouteMethod<HttpRouteHandler>* Find(const Route& route, std::string_view method) const;
  HttpResponse Run(const RouteMethod<HttpRouteHandler>& method, const HttpRequest& request);

  std::vector<Route> routes_;
  EventStreams events_;
};

// An ApiResponse as the connection sends it (JSON body, or `text` with its content type).
HttpResponse ToHttpResponse(const ApiResponse& response);

}  // namespace sindyrl
