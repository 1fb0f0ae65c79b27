#pragma once
// The v1 endpoints as plain functions of (path parameters, parsed body) → (status, JSON), so
// the transport (http_server.cpp) stays thin. Failures throw sindyrl::Error; the transport maps
// them to statuses in one place.

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "session_registry.hpp"

namespace sindyrl {

struct ApiResponse {
  int status = 200;
  nlohmann::json body;  // not sent when status is 204
  std::vector<std::pair<std::string, std::string>> headers;
};

class Api {
 public:
  explicit Api(SessionRegistry* registry) : registry_(registry) {}

  ApiResponse Health() const;
  ApiResponse Version() const;
  ApiResponse CreateSession(const nlohmann::json& body);
  ApiResponse ListSessions() const;
  ApiResponse GetSession(const std::string& id) const;
  ApiResponse DeleteSession(const std::string& id);
  ApiResponse AddTransitions(const std::string& id, const nlohmann::json& body);
  ApiResponse Refit(const std::string& id, const nlohmann::json& body);
  ApiResponse GetModel(const std::string& id) const;
  ApiResponse GetModelHistory(const std::string& id) const;
  ApiResponse Act(const std::string& id, const nlohmann::json& body);
  ApiResponse Predict(const std::string& id, const nlohmann::json& body) const;
  ApiResponse Step(const std::string& id, const nlohmann::json& body);

 private:
  // Error(kNotFound) when there is no such session.
  std::shared_ptr<Session> Get(const std::string& id) const;

  SessionRegistry* registry_;
};

}  // namespace sindyrl
