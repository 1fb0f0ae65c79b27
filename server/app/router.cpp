#include "app/router.hpp"

#include <algorithm>
#include <limits>
#include <new>

#include "codec/json_body.hpp"
#include "http/percent.hpp"
#include "spdlog/spdlog.h"
#include "ui/ui_assets.hpp"

namespace sindyrl {
namespace {

using nlohmann::json;

// The contract's status of each core error code.
constexpr std::pair<ErrorCode, int> kStatusOfCode[] = {
    {ErrorCode::kInvalidArgument, 400},    {ErrorCode::kNotFound, 404},
    {ErrorCode::kNotReady, 409},           {ErrorCode::kResourceExhausted, 429},
    {ErrorCode::kStorageUnavailable, 507}, {ErrorCode::kInternal, 500},
    {ErrorCode::kNoSolution, 422},
};

constexpr const char* kInternalMessage = "internal error; the daemon logged the details";

const std::string kUnmatched = "unmatched";

std::vector<std::string> SplitPath(std::string_view path) {
  std::vector<std::string> segments;
  if (path.empty() || path[0] != '/') return segments;
  size_t pos = 1;
  while (true) {
    const size_t slash = path.find('/', pos);
    segments.emplace_back(path.substr(pos, slash == std::string_view::npos ? slash : slash - pos));
    if (slash == std::string_view::npos) break;
    pos = slash + 1;
  }
  return segments;
}

json Body(const std::string& text, bool empty_is_object = false) {
  return ParseJsonBody(text, empty_is_object);
}

// The declared names, for a message ("start, limit"; "none").
std::string Names(const std::vector<QueryParam>& declared) {
  std::string out;
  for (const QueryParam& p : declared) out += (out.empty() ? "" : ", ") + p.name;
  return out.empty() ? "it takes none" : "it takes " + out;
}

int64_t ReadInteger(const QueryParam& p, const std::string& text) {
  const std::string range = " from " + std::to_string(p.lo) + " to " + std::to_string(p.hi);
  const bool digits = !text.empty() && std::all_of(text.begin(), text.end(),
                                                   [](char c) { return c >= '0' && c <= '9'; });
  if (!digits) {
    ThrowInvalid(p.name + " must be an integer" + range + ", not '" + Shown(text, 24) + "'");
  }
  // 18 digits always fit an int64; every declared range ends far below that.
  const int64_t v = text.size() <= 18 ? std::stoll(text) : std::numeric_limits<int64_t>::max();
  if (v < p.lo || v > p.hi) ThrowInvalid(p.name + " must be" + range + ", not " + Shown(text, 24));
  return v;
}

HttpResponse Internal(const HttpRequest& request, const std::string& what) {
  spdlog::error("{} {}: {}", request.method, Shown(request.path, 200), what);
  return ErrorResponse(500, "internal", kInternalMessage);
}

}  // namespace

QueryValues::QueryValues(const std::vector<QueryParam>& declared,
                         const std::multimap<std::string, std::string>& query) {
  for (auto it = query.begin(); it != query.end(); it = query.upper_bound(it->first)) {
    const auto p = std::find_if(declared.begin(), declared.end(),
                                [&](const QueryParam& d) { return d.name == it->first; });
    if (p == declared.end()) {
      ThrowInvalid("'" + Shown(it->first, 24) + "' is not a query parameter of this endpoint (" +
                   Names(declared) + ")");
    }
    // The last or the first would win silently, each the other's surprise.
    if (query.count(it->first) > 1) ThrowInvalid(p->name + " is given more than once");
    const std::string& text = it->second;
    if (p->kind == QueryParam::Kind::kInteger) {
      values_.emplace(p->name, ReadInteger(*p, text));
    } else if (p->kind == QueryParam::Kind::kChoice) {
      if (std::find(p->choices.begin(), p->choices.end(), text) == p->choices.end()) {
        std::string list;
        for (const std::string& c : p->choices) list += (list.empty() ? "" : ", ") + c;
        ThrowInvalid(p->name + " must be one of " + list + ", not '" + Shown(text, 24) + "'");
      }
      choices_.emplace(p->name, text);
    } else if (text == "true" || text == "false") {
      values_.emplace(p->name, text == "true" ? 1 : 0);
    } else {
      ThrowInvalid(p->name + " must be true or false, not '" + Shown(text, 24) + "'");
    }
  }
}

std::optional<bool> QueryValues::Boolean(std::string_view name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second != 0;
}

std::optional<int64_t> QueryValues::Integer(std::string_view name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::optional<std::string> QueryValues::Choice(std::string_view name) const {
  const auto it = choices_.find(name);
  if (it == choices_.end()) return std::nullopt;
  return it->second;
}

int HttpStatusOf(ErrorCode code) {
  for (const auto& [c, status] : kStatusOfCode) {
    if (c == code) return status;
  }
  return 500;
}

Issue RouterOptions::Validate() const {
  if (const Issue issue = events.Validate()) return issue->Under("events");
  return std::nullopt;
}

HttpResponse ToHttpResponse(const ApiResponse& r) {
  HttpResponse out;
  out.status = r.status;
  out.headers.assign(r.headers.begin(), r.headers.end());
  if (!r.content_type.empty()) {
    out.content_type = r.content_type;
    out.body = r.text;
  } else if (r.status != 204) {
    out.content_type = "application/json";
    out.body = r.body.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
  }
  return out;
}

Router::Router(Api* api, const Metrics* metrics, const SessionRegistry* registry,
               RouterOptions options)
    : events_(
          [api](const std::string& tenant, const std::string& id) { return api->Get(tenant, id); },
          options.events) {
  Api* a = api;
  Add("/healthz", {{"GET", [a](const RouteCall&) { return a->Health(); }}});
  Add("/metrics", {{"GET", [metrics, registry, this](const RouteCall&) {
                      ApiResponse r;
                      r.text = metrics->Render(*registry) + events_.RenderMetrics();
                      r.content_type = "text/plain; version=0.0.4; charset=utf-8";
                      return r;
                    }}});
  Add("/v1/version", {{"GET", [a](const RouteCall&) { return a->Version(); }}});
  Add("/v1/sessions",
      {{"GET", [a](const RouteCall& c) { return a->ListSessions(c.tenant); }},
       {"POST", [a](const RouteCall& c) { return a->CreateSession(c.tenant, Body(c.body)); }}});
  Add("/v1/sessions/{id}",
      {{"GET", [a](const RouteCall& c) { return a->GetSession(c.tenant, c.id); }},
       {"DELETE", [a](const RouteCall& c) { return a->DeleteSession(c.tenant, c.id); }}});
  Add("/v1/sessions/{id}/transitions",
      {{"GET",
        [a](const RouteCall& c) {
          return a->GetTransitions(c.tenant, c.id, c.query.Integer("start").value_or(0),
                                   c.query.Integer("limit").value_or(kDefaultTransitionPage));
        },
        {QueryParam::Integer("start", 0, kMaxBufferCapacity),
         QueryParam::Integer("limit", 1, kMaxTransitionPage)}},
       {"POST",
        [a](const RouteCall& c) { return a->AddTransitionsText(c.tenant, c.id, c.body); }}});
  Add("/v1/sessions/{id}/refit",
      {{"POST", [a](const RouteCall& c) { return a->Refit(c.tenant, c.id, Body(c.body, true)); }}});
  Add("/v1/sessions/{id}/model", {{"GET",
                                   [a](const RouteCall& c) {
                                     return a->GetModel(c.tenant, c.id,
                                                        c.query.Boolean("members").value_or(false));
                                   },
                                   {QueryParam::Boolean("members")}}});
  Add("/v1/sessions/{id}/model/code",
      {{"GET",
        [a](const RouteCall& c) { return a->GetModelCode(c.tenant, c.id, c.query.Choice("lang")); },
        {QueryParam::Choice("lang", {"c", "python", "latex"})}}});
  Add("/v1/sessions/{id}/model/history",
      {{"GET", [a](const RouteCall& c) { return a->GetModelHistory(c.tenant, c.id); }}});
  Add("/v1/sessions/{id}/policy",
      {{"GET",
        [a](const RouteCall& c) {
          return a->GetPolicy(c.tenant, c.id, c.query.Boolean("weights").value_or(false));
        },
        {QueryParam::Boolean("weights")}}});
  Add("/v1/sessions/{id}/act",
      {{"POST", [a](const RouteCall& c) { return a->Act(c.tenant, c.id, Body(c.body)); }}});
  Add("/v1/sessions/{id}/predict",
      {{"POST", [a](const RouteCall& c) { return a->Predict(c.tenant, c.id, Body(c.body)); }}});
  Add("/v1/sessions/{id}/linearize",
      {{"POST", [a](const RouteCall& c) { return a->Linearize(c.tenant, c.id, Body(c.body)); }}});
  Add("/v1/sessions/{id}/lqr",
      {{"POST", [a](const RouteCall& c) { return a->Lqr(c.tenant, c.id, Body(c.body)); }}});
  Add("/v1/sessions/{id}/step",
      {{"POST", [a](const RouteCall& c) { return a->Step(c.tenant, c.id, Body(c.body)); }}});
  EventStreams* events = &events_;
  AddHttp("/v1/sessions/{id}/events", {{"GET", [events](const RouteCall& c) {
                                          return events->Open(c.tenant, c.id,
                                                              c.request.Header("last-event-id"));
                                        }}});
  // The page: no session work, no token (ui/ui_assets.hpp).
  AddHttp("/ui", {{"GET", [](const RouteCall&) { return UiPage(); }}});
  AddHttp("/ui/sessions/{id}", {{"GET", [](const RouteCall&) { return UiPage(); }}});
  AddHttp("/ui/assets/{id}", {{"GET", [](const RouteCall& c) { return UiAssetResponse(c.id); }}});
}

void Router::Add(std::string name, std::vector<RouteMethod<RouteHandler>> methods) {
  std::vector<RouteMethod<HttpRouteHandler>> http;
  for (auto& m : methods) {
    http.emplace_back(
        m.method, [h = std::move(m.handler)](const RouteCall& c) { return ToHttpResponse(h(c)); },
        std::move(m.query));
  }
  AddHttp(std::move(name), std::move(http));
}

void Router::AddHttp(std::string name, std::vector<RouteMethod<HttpRouteHandler>> methods) {
  Route r;
  r.segments = SplitPath(name);
  for (size_t i = 0; i < r.segments.size(); ++i) {
    if (r.segments[i] == "{id}") r.id_segment = static_cast<int>(i);
  }
  r.name = std::move(name);
  r.methods = std::move(methods);
  routes_.push_back(std::move(r));
}

void Router::Match(HttpRequest& request) const {
  request.route = -1;
  const std::vector<std::string> segments = SplitPath(request.path);
  for (size_t i = 0; i < routes_.size(); ++i) {
    const Route& r = routes_[i];
    if (r.segments.size() != segments.size()) continue;
    bool match = true;
    for (size_t k = 0; k < segments.size() && match; ++k) {
      // Decoded per segment, so an encoded '/' ("%2F") stays inside its segment.
      const std::string decoded = PercentDecode(segments[k], false);
      match = static_cast<int>(k) == r.id_segment ? !decoded.empty() : decoded == r.segments[k];
    }
    if (match) {
      request.route = static_cast<int>(i);
      return;
    }
  }
}

const std::string& Router::RouteName(int route) const {
  if (route < 0 || route >= static_cast<int>(routes_.size())) return kUnmatched;
  return routes_[static_cast<size_t>(route)].name;
}

std::string Router::SessionId(const HttpRequest& request) const {
  if (request.route < 0 || request.route >= static_cast<int>(routes_.size())) return "";
  const Route& r = routes_[static_cast<size_t>(request.route)];
  if (r.id_segment < 0) return "";
  const std::vector<std::string> segments = SplitPath(request.path);
  if (static_cast<size_t>(r.id_segment) >= segments.size()) return "";
  return PercentDecode(segments[static_cast<size_t>(r.id_segment)], false);
}

std::string Router::Allow(int route) const {
  std::string allow;
  if (route < 0 || route >= static_cast<int>(routes_.size())) return allow;
  for (const auto& m : routes_[static_cast<size_t>(route)].methods) {
    allow += (allow.empty() ? "" : ", ") + m.method;
    if (m.method == "GET") allow += ", HEAD";
  }
  return allow;
}

const RouteMethod<HttpRouteHandler>* Router::Find(const Route& route,
                                                  std::string_view method) const {
  const std::string_view m = method == "HEAD" ? std::string_view("GET") : method;
  for (const auto& r : route.methods) {
    if (r.method == m) return &r;
  }
  return nullptr;
}

std::vector<QueryParam> Router::QueryParams(int route, std::string_view method) const {
  if (route < 0 || route >= static_cast<int>(routes_.size())) return {};
  const RouteMethod<HttpRouteHandler>* m = Find(routes_[static_cast<size_t>(route)], method);
  return m ? m->query : std::vector<QueryParam>{};
}

bool Router::Serves(int route, std::string_view method) const {
  if (route < 0 || route >= static_cast<int>(routes_.size())) return false;
  return Find(routes_[static_cast<size_t>(route)], method) != nullptr;
}

HttpResponse Router::Handle(const HttpRequest& request) {
  if (request.route < 0 || request.route >= static_cast<int>(routes_.size())) {
    return ErrorResponse(404, "not_found",
                         "no route " + request.method + " " + Shown(request.path, 200));
  }
  const Route& route = routes_[static_cast<size_t>(request.route)];
  if (request.method == "OPTIONS") {
    HttpResponse r;
    r.status = 204;
    r.headers.emplace_back("Allow", Allow(request.route) + ", OPTIONS");
    return r;
  }
  const RouteMethod<HttpRouteHandler>* method = Find(route, request.method);
  if (!method) {
    HttpResponse r = ErrorResponse(405, "method_not_allowed",
                                   request.method + " is not allowed on " +
                                       Shown(request.path, 200) + "; use " + Allow(request.route));
    r.headers.emplace_back("Allow", Allow(request.route));
    return r;
  }
  return Run(*method, request);
}

HttpResponse Router::Run(const RouteMethod<HttpRouteHandler>& method, const HttpRequest& request) {
  const HttpRouteHandler& handler = method.handler;
  try {
    const std::string id = SessionId(request);
    // Checked for every route in one place, before any work (and before the session is found).
    const QueryValues query(method.query, request.query);
    const RouteCall call{request.tenant, id, query, request.body, request};
    return handler(call);
  } catch (const InvalidJson& e) {
    return ErrorResponse(400, "invalid_json", e.what());
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kInternal) {
      return Internal(request, std::string("internal error: ") + e.what());
    }
    return ErrorResponse(HttpStatusOf(e.code()), ErrorCodeName(e.code()), e.what());
  } catch (const std::bad_alloc&) {
    return Internal(request, "out of memory");
  } catch (const std::exception& e) {
    return Internal(request, std::string("unexpected exception: ") + e.what());
  } catch (...) {
    return Internal(request, "unknown exception");
  }
}

}  // namespace sindyrl
