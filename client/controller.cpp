#include "controller.hpp"

#include <cmath>
#include <stdexcept>

#include "http_client.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

// The first action of an act/step answer, checked.
double ActionOf(const json& r, const std::string& what) {
  if (!r.is_object() || !r.contains("u") || !r["u"].is_array() || r["u"].size() != 1 ||
      !r["u"][0].is_number()) {
    throw std::runtime_error(what + ": the daemon's answer has no one-element numeric 'u'");
  }
  const double u = r["u"][0].get<double>();
  if (!std::isfinite(u)) throw std::runtime_error(what + ": the daemon's action is not finite");
  return u;
}

int64_t VersionOf(const json& r) {
  return r.is_object() && r.contains("model_version") && r["model_version"].is_number_integer()
             ? r["model_version"].get<int64_t>()
             : 0;
}

json TransitionJson(const ObservedTransition& tr) {
  return {{"x", JsonVector(tr.x)}, {"u", {tr.u}}, {"x_next", JsonVector(tr.x_next)}, {"t", tr.t}};
}

}  // namespace

json JsonVector(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

// ---- oracle ----

OracleController::OracleController(const Environment& env, const PlannerOptions& planner)
    : planner_(MakePlanner(planner)), problem_(env.Problem()), truth_(env.TrueModel()) {}

double OracleController::Act(const Eigen::VectorXd& obs, double t) {
  return planner_->Plan(*truth_, problem_, obs, t).action(0);
}

double OracleController::Step(const ObservedTransition& transition, double t_next) {
  return Act(transition.x_next, t_next);
}

// ---- session ----

SessionController::SessionController(HttpClient* http, std::string base, json act_options,
                                     ModelObserver on_model)
    : http_(http),
      base_(std::move(base)),
      act_options_(std::move(act_options)),
      on_model_(std::move(on_model)) {}

json SessionController::WithActOptions(json body) const {
  if (scored_) {
    for (const auto& [k, v] : act_options_.items()) body[k] = v;
  }
  return body;
}

void SessionController::Observe(int64_t version) {
  version_ = version;
  if (version_ == observed_version_) return;
  observed_version_ = version_;
  if (on_model_) on_model_(version_, stored_);
}

void SessionController::set_model_version(int64_t version) { Observe(version); }

double SessionController::Act(const Eigen::VectorXd& obs, double t) {
  const std::string what = "POST " + base_ + "/act";
  const json r = http_->Post(base_ + "/act", WithActOptions({{"x", JsonVector(obs)}, {"t", t}}));
  const double u = ActionOf(r, what);
  Observe(VersionOf(r));
  return u;
}

double SessionController::Step(const ObservedTransition& transition, double t_next) {
  const std::string what = "POST " + base_ + "/step";
  const json r = http_->Post(
      base_ + "/step", WithActOptions({{"transition", TransitionJson(transition)}, {"t", t_next}}));
  const double u = ActionOf(r, what);
  ++stored_;
  Observe(VersionOf(r));
  return u;
}

void SessionController::Store(const ObservedTransition& transition) {
  const json r =
      http_->Post(base_ + "/transitions", {{"transitions", {TransitionJson(transition)}}});
  ++stored_;
  Observe(VersionOf(r));
}

}  // namespace sindyrl
