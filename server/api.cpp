#include "api.hpp"

#include "config_json.hpp"
#include "core/error.hpp"

namespace sindyrl {
namespace {

using nlohmann::json;

ApiResponse Ok(json body, int status = 200) { return ApiResponse{status, std::move(body), {}}; }

}  // namespace

std::shared_ptr<Session> Api::Get(const std::string& id) const {
  auto session = registry_->Find(id);
  if (!session) {
    const std::string shown = id.size() > 64 ? id.substr(0, 61) + "..." : id;
    throw Error(ErrorCode::kNotFound, "no session '" + shown + "'");
  }
  return session;
}

ApiResponse Api::Health() const { return Ok({{"status", "ok"}}); }

ApiResponse Api::Version() const {
  return Ok({{"name", "sindyrld"}, {"version", SINDYRL_VERSION}, {"api", "v1"}});
}

ApiResponse Api::CreateSession(const json& body) {
  auto session = registry_->Create(ParseSessionConfig(body));
  ApiResponse r = Ok(SessionToJson(*session), 201);
  r.headers.emplace_back("Location", "/v1/sessions/" + session->id());
  return r;
}

ApiResponse Api::ListSessions() const {
  json list = json::array();
  for (const auto& s : registry_->List()) list.push_back(SessionSummaryToJson(*s));
  return Ok({{"sessions", list}});
}

ApiResponse Api::GetSession(const std::string& id) const { return Ok(SessionToJson(*Get(id))); }

ApiResponse Api::DeleteSession(const std::string& id) {
  if (!registry_->Remove(id)) Get(id);  // throws the not_found error
  return ApiResponse{204, nullptr, {}};
}

ApiResponse Api::AddTransitions(const std::string& id, const json& body) {
  auto session = Get(id);
  const TransitionsRequest req = ParseTransitionsRequest(body, session->config());
  return Ok(PushResultToJson(session->AddTransitions(req.batch, req.has_t)));
}

ApiResponse Api::Refit(const std::string& id, const json& body) {
  auto session = Get(id);
  const std::optional<int64_t> window = ParseRefitRequest(body);
  const SnapshotPtr snapshot = session->Refit(window);
  return Ok({{"model", ModelSnapshotToJson(*snapshot, session->config())}});
}

ApiResponse Api::GetModel(const std::string& id) const {
  auto session = Get(id);
  // A dqn session has no fitted model, but its Q-network is what a client inspects instead.
  if (const std::optional<DqnStats> stats = session->agent_stats()) {
    return Ok(DqnReportToJson(session->config(), *stats));
  }
  const SnapshotPtr snapshot = session->current_model();
  if (!snapshot) {
    throw Error(ErrorCode::kNotReady,
                "this session has no fitted model yet; push transitions and refit first");
  }
  return Ok(ModelSnapshotToJson(*snapshot, session->config()));
}

ApiResponse Api::GetModelHistory(const std::string& id) const {
  auto session = Get(id);
  json models = json::array();
  for (const SnapshotPtr& m : session->history()) {
    models.push_back(ModelSnapshotToJson(*m, session->config()));
  }
  return Ok({{"models", models}, {"limit", session->config().history_limit}});
}

ApiResponse Api::Act(const std::string& id, const json& body) {
  auto session = Get(id);
  const ActRequest req = ParseActRequest(body, session->config());
  return Ok(ActResultToJson(session->Act(req.x, req.t, req.options)));
}

ApiResponse Api::Predict(const std::string& id, const json& body) const {
  auto session = Get(id);
  const PredictRequest req = ParsePredictRequest(body, session->config());
  return Ok(StatesToJson(session->Predict(req.x, req.u, req.t)));
}

ApiResponse Api::Step(const std::string& id, const json& body) {
  auto session = Get(id);
  // The whole body is validated before anything is stored.
  const StepRequest req = ParseStepRequest(body, session->config());
  const PushResult push = session->AddTransitions(req.transition.batch, req.transition.has_t);
  const ActResult act = session->Act(req.transition.batch[0].x_next, req.t, req.options);
  return Ok(StepResultToJson(push, act));
}

}  // namespace sindyrl
