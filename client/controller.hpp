#pragma once
// What chooses the action in an episode: a daemon session (the daemon plans or its DQN acts),
// the core's planner client side with the true dynamics (the oracle), or the zero action. The
// episode loop (episode.hpp) drives every one the same way: Act at the first observation, Step
// with each transition but the last (it stores the transition and answers the next action),
// Store with the last.

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "envs.hpp"

namespace sindyrl {

class HttpClient;

// One transition as the controller sees it: observations, the clipped action, x's time.
struct ObservedTransition {
  Eigen::VectorXd x, x_next;
  double u = 0.0;
  double t = 0.0;
};

class Controller {
 public:
  virtual ~Controller() = default;
  // Before each episode. scored: false for an agent's training episodes (a DQN acts
  // ε-greedily there even when its scored episodes ask for greedy actions).
  virtual void BeginEpisode(bool scored) { (void)scored; }
  // The action at the episode's first observation.
  virtual double Act(const Eigen::VectorXd& obs, double t) = 0;
  // Learns from the transition and answers the action at its x_next, at t_next.
  virtual double Step(const ObservedTransition& transition, double t_next) = 0;
  // Learns from the episode's last transition (no action follows).
  virtual void Store(const ObservedTransition& transition) = 0;
  // The model version the latest answer came from (0: none, or no model).
  virtual int64_t model_version() const { return 0; }
};

// u = 0 throughout.
class ZeroController : public Controller {
 public:
  double Act(const Eigen::VectorXd&, double) override { return 0.0; }
  double Step(const ObservedTransition&, double) override { return 0.0; }
  void Store(const ObservedTransition&) override {}
};

// The true dynamics in the core's planner, client side; learns nothing.
class OracleController : public Controller {
 public:
  OracleController(const Environment& env, const PlannerOptions& planner);
  double Act(const Eigen::VectorXd& obs, double t) override;
  double Step(const ObservedTransition& transition, double t_next) override;
  void Store(const ObservedTransition&) override {}

 private:
  std::unique_ptr<Planner> planner_;
  ControlProblem problem_;
  ModelPtr truth_;
};

// A daemon session at /v1/sessions/{id}: act, then one POST .../step per transition, the last
// through POST .../transitions. act_options go into every act and step of a scored episode.
class SessionController : public Controller {
 public:
  // on_model(version, transitions stored so far) runs whenever an answer carries a new model
  // version (not for version 0).
  using ModelObserver = std::function<void(int64_t version, int64_t stored)>;
  SessionController(HttpClient* http, std::string base, nlohmann::json act_options,
                    ModelObserver on_model);

  void BeginEpisode(bool scored) override { scored_ = scored; }
  double Act(const Eigen::VectorXd& obs, double t) override;
  double Step(const ObservedTransition& transition, double t_next) override;
  void Store(const ObservedTransition& transition) override;
  int64_t model_version() const override { return version_; }

  // A version learned outside the episode loop (sindy-offline's refit).
  void set_model_version(int64_t version);

 private:
  nlohmann::json WithActOptions(nlohmann::json body) const;
  void Observe(int64_t version);

  HttpClient* http_;
  std::string base_;
  nlohmann::json act_options_;
  ModelObserver on_model_;
  bool scored_ = true;
  int64_t version_ = 0, observed_version_ = 0;
  int64_t stored_ = 0;  // transitions the episode loop pushed
};

// The JSON array of a vector's components.
nlohmann::json JsonVector(const Eigen::VectorXd& v);

}  // namespace sindyrl
