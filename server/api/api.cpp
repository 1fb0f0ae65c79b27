#include "api/api.hpp"

#include <algorithm>
#include <chrono>
#include <optional>

#include "codec/fast_transitions.hpp"
#include "codec/json_body.hpp"
#include "codec/request_codec.hpp"
#include "codec/session_config_codec.hpp"
#include "codec/session_json.hpp"
#include "core/error.hpp"
#include "limits/budget.hpp"

namespace sindyrl {
namespace {

using nlohmann::json;

ApiResponse Ok(json body, int status = 200) {
  ApiResponse r;
  r.status = status;
  r.body = std::move(body);
  return r;
}

// A client's id for a message: printable ASCII as is, any other byte as %XX (as it would be
// sent in a path), so that a NUL cannot cut the message (what() is a C string) nor a newline
// split a log line; longer than 64 characters: cut, with "...".
std::string ShownId(const std::string& id) {
  std::string out;
  for (const char c : id) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out.push_back(c);
    } else {
      out.push_back('%');
      out.push_back("0123456789ABCDEF"[u >> 4]);
      out.push_back("0123456789ABCDEF"[u & 15]);
    }
  }
  return out.size() > 64 ? out.substr(0, 61) + "..." : out;
}

// Session::Act, its time reported to the session's activity (the session list shows it).
ActResult TimedAct(Session& session, const Eigen::VectorXd& x, double t,
                   const ActOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  ActResult r = session.Act(x, t, options);
  session.activity().ActTimed(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return r;
}

}  // namespace

std::shared_ptr<Session> Api::Get(const std::string& tenant, const std::string& id) const {
  auto session = registry_->Find(id, tenant);
  if (!session) throw Error(ErrorCode::kNotFound, "no session '" + ShownId(id) + "'");
  return session;
}

void Api::CountFit(const ModelSnapshot* m) const {
  if (!metrics_ || !m) return;
  metrics_->CountRefit(m->fit_seconds());
}

void Api::CountPush(const PushResult& push, const Session& session) const {
  if (!metrics_) return;
  metrics_->CountTransitions(push.accepted);
  // The fit this push triggered is the current model, unless another request's fit has
  // already replaced it (then that one's seconds are counted twice and this one's not).
  if (push.refit) CountFit(session.current_model().get());
}

ApiResponse Api::Health() const { return Ok({{"status", "ok"}}); }

ApiResponse Api::Version() const {
  return Ok({{"name", "sindyrld"}, {"version", SINDYRL_VERSION}, {"api", "v1"}});
}

ApiResponse Api::CreateSession(const std::string& tenant, const json& body) {
  SessionConfig config = ParseSessionConfig(body, ConfigSource::kRequest);
  CheckSessionLimits(config, limits_);
  auto session = registry_->Create(std::move(config), tenant);
  ApiResponse r = Ok(SessionToJson(*session), 201);
  r.headers.emplace_back("Location", "/v1/sessions/" + session->id());
  return r;
}

ApiResponse Api::ListSessions(const std::string& tenant) const {
  json list = json::array();
  for (const auto& s : registry_->List(tenant)) list.push_back(SessionSummaryToJson(*s));
  return Ok({{"sessions", list}});
}

ApiResponse Api::GetSession(const std::string& tenant, const std::string& id) const {
  return Ok(SessionToJson(*Get(tenant, id)));
}

ApiResponse Api::DeleteSession(const std::string& tenant, const std::string& id) {
  if (!registry_->Remove(id, tenant)) Get(tenant, id);  // throws the not_found error
  return Ok(nullptr, 204);
}

ApiResponse Api::AddTransitions(const std::string& tenant, const std::string& id,
                                const json& body) {
  auto session = Get(tenant, id);
  const TransitionsRequest req = ParseTransitionsRequest(body, session->config());
  const PushResult push = session->AddTransitions(req.batch, req.has_t);
  CountPush(push, *session);
  return Ok(PushResultToJson(push));
}

ApiResponse Api::AddTransitionsText(const std::string& tenant, const std::string& id,
                                    const std::string& body) {
  if (auto session = registry_->Find(id, tenant)) {
    if (const std::optional<TransitionsRequest> req =
            FastParseTransitions(body, session->config())) {
      const PushResult push = session->AddTransitions(req->batch, req->has_t);
      CountPush(push, *session);
      return Ok(PushResultToJson(push));
    }
  }
  return AddTransitions(tenant, id, ParseJsonBody(body, false));
}

namespace {

constexpr int64_t kDefaultTransitionPage = 1000;
constexpr int64_t kMaxTransitionPage = 10000;

// A query parameter that must be a decimal integer in [lo, hi]; `fallback` when absent.
int64_t QueryInteger(const std::multimap<std::string, std::string>& query, const char* name,
                     int64_t lo, int64_t hi, int64_t fallback) {
  const auto [first, last] = query.equal_range(name);
  if (first == last) return fallback;
  if (std::next(first) != last) ThrowInvalid(std::string(name) + " is given more than once");
  const std::string& text = first->second;
  const std::string shown = text.size() > 24 ? text.substr(0, 21) + "..." : text;
  const std::string range = " from " + std::to_string(lo) + " to " + std::to_string(hi);
  if (text.empty() || text.size() > 19 ||
      !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    ThrowInvalid(std::string(name) + " must be an integer" + range + ", not '" + shown + "'");
  }
  const int64_t v = std::stoll(text);
  if (v < lo || v > hi) {
    ThrowInvalid(std::string(name) + " must be" + range + ", not " + text);
  }
  return v;
}

}  // namespace

ApiResponse Api::GetTransitions(const std::string& tenant, const std::string& id,
                                const std::multimap<std::string, std::string>& query) const {
  auto session = Get(tenant, id);
  for (const auto& [key, value] : query) {
    if (key != "start" && key != "limit") {
      const std::string shown = key.size() > 24 ? key.substr(0, 21) + "..." : key;
      ThrowInvalid("'" + shown + "' is not a query parameter of this endpoint (start, limit)");
    }
  }
  const int64_t start = QueryInteger(query, "start", 0, kMaxBufferCapacity, 0);
  const int64_t limit = QueryInteger(query, "limit", 1, kMaxTransitionPage, kDefaultTransitionPage);
  return Ok(TransitionPageToJson(session->ReadTransitions(start, limit)));
}

ApiResponse Api::Refit(const std::string& tenant, const std::string& id, const json& body) {
  auto session = Get(tenant, id);
  const RefitRequest req = ParseRefitRequest(body);
  if (req.draws) CheckRefitRows(session->config(), req.draws->rows, limits_);
  const SnapshotPtr snapshot = session->Refit(req.window, req.draws ? &*req.draws : nullptr);
  CountFit(snapshot.get());
  return Ok({{"model", ModelSnapshotToJson(*snapshot, session->config())}});
}

ApiResponse Api::GetModel(const std::string& tenant, const std::string& id,
                          const std::multimap<std::string, std::string>& query) const {
  auto session = Get(tenant, id);
  bool members = false;
  for (const auto& [key, value] : query) {
    if (key != "members") {
      const std::string shown = key.size() > 24 ? key.substr(0, 21) + "..." : key;
      ThrowInvalid("'" + shown + "' is not a query parameter of this endpoint (members)");
    }
    if (value != "true" && value != "false") {
      ThrowInvalid("members must be true or false, not '" + value.substr(0, 24) + "'");
    }
    members = value == "true";
  }
  // A learner without a dynamics model (dqn) reports its own state instead.
  if (std::optional<json> report = LearnerReportToJson(*session)) return Ok(std::move(*report));
  const SnapshotPtr snapshot = session->current_model();
  if (!snapshot) {
    throw Error(ErrorCode::kNotReady,
                "this session has no fitted model yet; push transitions and refit first");
  }
  return Ok(ModelSnapshotToJson(*snapshot, session->config(), members));
}

ApiResponse Api::GetModelHistory(const std::string& tenant, const std::string& id) const {
  auto session = Get(tenant, id);
  json models = json::array();
  for (const SnapshotPtr& m : session->history()) {
    models.push_back(ModelSnapshotToJson(*m, session->config()));
  }
  return Ok({{"models", models}, {"limit", session->config().history_limit}});
}

ApiResponse Api::Act(const std::string& tenant, const std::string& id, const json& body) {
  auto session = Get(tenant, id);
  const ActRequest req = ParseActRequest(body, session->config());
  return Ok(ActResultToJson(TimedAct(*session, req.x, req.t, req.options)));
}

ApiResponse Api::Predict(const std::string& tenant, const std::string& id, const json& body) const {
  auto session = Get(tenant, id);
  const PredictRequest req = ParsePredictRequest(body, session->config());
  return Ok(StatesToJson(session->Predict(req.x, req.u, req.t)));
}

ApiResponse Api::Step(const std::string& tenant, const std::string& id, const json& body) {
  auto session = Get(tenant, id);
  // The whole body is validated before anything is stored.
  const StepRequest req = ParseStepRequest(body, session->config());
  const PushResult push = session->AddTransitions(req.transition.batch, req.transition.has_t);
  CountPush(push, *session);
  const ActResult act = TimedAct(*session, req.transition.batch[0].x_next, req.t, req.options);
  return Ok(StepResultToJson(push, act));
}

}  // namespace sindyrl
