#pragma once
// The v1 endpoints as plain functions of (path parameters, parsed body) → (status, JSON), so
// the HTTP layer stays thin. Failures throw sindyrl::Error; the router (app/router.cpp) maps
// them to statuses in one place.

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "limits/budget.hpp"
#include "metrics/metrics.hpp"
#include "registry/session_registry.hpp"

namespace sindyrl {

// GET .../transitions pages: `limit` by default and at most.
inline constexpr int64_t kDefaultTransitionPage = 1000;
inline constexpr int64_t kMaxTransitionPage = 10000;

struct ApiResponse {
  int status = 200;
  nlohmann::json body;  // not sent when status is 204
  std::vector<std::pair<std::string, std::string>> headers;
  // When content_type is set, `text` is sent as is instead of `body` (GET /metrics).
  std::string text;
  std::string content_type;
};

class Api {
 public:
  // `metrics` (may be null) counts transitions and fits; `limits` apply to new sessions.
  explicit Api(SessionRegistry* registry, Metrics* metrics = nullptr, SessionLimits limits = {})
      : registry_(registry), metrics_(metrics), limits_(limits) {}

  ApiResponse Health() const;
  ApiResponse Version() const;
  // `tenant`: who is asking (the transport authenticates); a session of another tenant is
  // answered as one that does not exist.
  ApiResponse CreateSession(const std::string& tenant, const nlohmann::json& body);
  ApiResponse ListSessions(const std::string& tenant) const;
  ApiResponse GetSession(const std::string& tenant, const std::string& id) const;
  ApiResponse DeleteSession(const std::string& tenant, const std::string& id);
  ApiResponse AddTransitions(const std::string& tenant, const std::string& id,
                             const nlohmann::json& body);
  // The same from the body's text: the hot path (codec/fast_transitions) when the body is
  // plain and the session exists, else exactly AddTransitions(tenant, id, ParseJsonBody(body)).
  ApiResponse AddTransitionsText(const std::string& tenant, const std::string& id,
                                 const std::string& body);
  // GET .../transitions?start=S&limit=N: the stored transitions, oldest first (the router
  // has checked start and limit against their ranges below).
  ApiResponse GetTransitions(const std::string& tenant, const std::string& id, int64_t start,
                             int64_t limit) const;
  ApiResponse Refit(const std::string& tenant, const std::string& id, const nlohmann::json& body);
  // GET .../model[?members=true]: an ensemble's members too when asked.
  ApiResponse GetModel(const std::string& tenant, const std::string& id,
                       bool members = false) const;
  // GET .../model/code?lang=c|python|latex (the router has checked lang's value): the current
  // sparse model, explicit or mass-matrix, as code (text/plain); an nn model or a session
  // without a model is refused naming lang.
  ApiResponse GetModelCode(const std::string& tenant, const std::string& id,
                           const std::optional<std::string>& lang) const;
  // GET .../policy[?weights=true]: a dyna session's newest trained policy (the networks'
  // weights too when asked); 409 not_ready before the first, 400 for another agent.kind.
  ApiResponse GetPolicy(const std::string& tenant, const std::string& id, bool weights) const;
  ApiResponse GetModelHistory(const std::string& tenant, const std::string& id) const;
  ApiResponse Act(const std::string& tenant, const std::string& id, const nlohmann::json& body);
  ApiResponse Predict(const std::string& tenant, const std::string& id,
                      const nlohmann::json& body) const;
  ApiResponse Step(const std::string& tenant, const std::string& id, const nlohmann::json& body);
  // POST .../linearize: the model's A, B and the planner step's A_d, B_d at (x, u, t).
  ApiResponse Linearize(const std::string& tenant, const std::string& id,
                        const nlohmann::json& body) const;
  // POST .../lqr: the infinite-horizon discrete LQR of the step's (A_d, B_d) at (x, u, t).
  ApiResponse Lqr(const std::string& tenant, const std::string& id,
                  const nlohmann::json& body) const;

  // The session; Error(kNotFound) when there is no such session of this tenant, with the
  // message of every session route (the event streams find sessions through it too).
  std::shared_ptr<Session> Get(const std::string& tenant, const std::string& id) const;

 private:
  // Counts a push's transitions and, when it refit, the fit.
  void CountPush(const PushResult& push, const Session& session) const;
  void CountFit(const ModelSnapshot* snapshot) const;

  SessionRegistry* registry_;
  Metrics* metrics_;
  SessionLimits limits_;
};

}  // namespace sindyrl
