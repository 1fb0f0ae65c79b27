#pragma once
// A daemon session for one of the report's API experiments (the LQR balance, the mechanics
// fits): created from a body, deleted when it goes out of scope, however the experiment ends.

#include <nlohmann/json.hpp>
#include <string>

#include "http_client.hpp"

namespace sindyrl {

class ScopedSession {
 public:
  ScopedSession(HttpClient* http, const nlohmann::json& body) : http_(http) {
    base_ = "/v1/sessions/" + http->Post("/v1/sessions", body)["id"].get<std::string>();
  }
  ~ScopedSession() {
    try {
      http_->Delete(base_);
    } catch (...) {
      // The daemon may be gone; nothing to clean.
    }
  }
  ScopedSession(const ScopedSession&) = delete;
  ScopedSession& operator=(const ScopedSession&) = delete;

  // "/v1/sessions/ID".
  const std::string& base() const { return base_; }

 private:
  HttpClient* http_;
  std::string base_;
};

}  // namespace sindyrl
