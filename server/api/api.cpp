#include "api/api.hpp"

#include <algorithm>
#include <chrono>
#include <optional>

#include <spdlog/spdlog.h>

#include "codec/fast_transitions.hpp"
#include "codec/json_body.hpp"
#include "codec/policy_json.hpp"
#include "codec/request_codec.hpp"
#include "codec/session_config_codec.hpp"
#include "codec/session_json.hpp"
#include "core/error.hpp"
#include "export/model_code.hpp"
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

// Session::Act, its time reported to the session's activity (the session list shows it).
ActResult TimedAct(Session& session, const Eigen::VectorXd& x, double t,
                   const ActOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  ActResult r = session.Act(x, t, options);
  session.activity().ActTimed(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return r;
}

// The model linearize and lqr differentiate, refused as predict refuses it: 400 for a session
// without a dynamics model (dqn), 409 before the first fit.
SnapshotPtr ModelToLinearize(const Session& session, const char* what) {
  if (!session.learner().has_model()) {
    ThrowInvalid(session.learner().no_model_reason() + ", so it has no model to " + what);
  }
  SnapshotPtr snapshot = session.current_model();
  if (!snapshot) {
    throw Error(ErrorCode::kNotReady,
                "this session has no fitted model yet; push transitions and refit first");
  }
  return snapshot;
}

// One step's linearization with the model's own Jacobian; refused (no_solution) where the model
// overflows, so that no null reaches the answer.
struct PointLinearization {
  Eigen::MatrixXd a, b;
  StepLinearization step;
};
PointLinearization LinearizeAt(const DynamicsModel& model, const SessionConfig& config,
                               const ControlProblem& problem, const Eigen::VectorXd& x,
                               const Eigen::VectorXd& u, double t) {
  PointLinearization p;
  model.Jacobian(x, u, t, &p.a, &p.b);
  p.step = LinearizeStep(model, problem, config.planner.integrator, x, u, t);
  if (!p.a.allFinite() || !p.b.allFinite() || !p.step.a.allFinite() || !p.step.b.allFinite()) {
    throw Error(ErrorCode::kNoSolution,
                "the model's derivatives are not finite at this x and u (it overflows there)");
  }
  return p;
}

}  // namespace

std::shared_ptr<Session> Api::Get(const std::string& tenant, const std::string& id) const {
  auto session = registry_->Find(id, tenant);
  if (!session)
    throw Error(ErrorCode::kNotFound, "no session '" + ShownText(id, 64, Notation::kPercent) + "'");
  return session;
}

void Api::CountFit(const ModelSnapshot* m) const {
  if (!metrics_ || !m) return;
  metrics_->CountRefit(m->fit_seconds());
}

void Api::CountPush(const PushResult& push, const Session& session) const {
  // The automatic refit that the fit refused (a mass-matrix model's det-M guard) kept the
  // previous model; the push itself succeeded, so the reason goes to the log.
  if (!push.refit_refused.empty()) {
    spdlog::warn("session {}: automatic refit refused: {}", session.id(), push.refit_refused);
  }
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

ApiResponse Api::GetTransitions(const std::string& tenant, const std::string& id, int64_t start,
                                int64_t limit) const {
  auto session = Get(tenant, id);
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

ApiResponse Api::GetModel(const std::string& tenant, const std::string& id, bool members) const {
  auto session = Get(tenant, id);
  // A learner without a dynamics model (dqn) reports its own state instead.
  if (std::optional<json> report = LearnerReportToJson(*session)) return Ok(std::move(*report));
  const SnapshotPtr snapshot = session->current_model();
  if (!snapshot) {
    throw Error(ErrorCode::kNotReady,
                "this session has no fitted model yet; push transitions and refit first");
  }
  return Ok(ModelSnapshotToJson(*snapshot, session->config(), members));
}

ApiResponse Api::GetModelCode(const std::string& tenant, const std::string& id,
                              const std::optional<std::string>& lang_name) const {
  auto session = Get(tenant, id);
  const std::optional<CodeLanguage> lang = lang_name ? ParseCodeLanguage(*lang_name) : std::nullopt;
  if (!lang) ThrowInvalid("lang is required: c, python or latex");
  const std::string asked = std::string("lang=") + CodeLanguageName(*lang);
  if (!session->learner().has_model()) {
    ThrowInvalid(asked + ": " + session->learner().no_model_reason() +
                 ", so it has no model to export");
  }
  const SnapshotPtr snapshot = session->current_model();
  if (!snapshot) {
    throw Error(ErrorCode::kNotReady,
                "this session has no fitted model yet; push transitions and refit first");
  }
  // A network has no terms to write: its thousands of weights as code would be no more
  // readable than predict, and it evaluates in float32, so no export would match it.
  const SparseModel* sparse = snapshot->sparse();
  const MassMatrixModel* mass = snapshot->mass_matrix();
  if (!sparse && !mass) {
    ThrowInvalid(asked + ": a model of kind " + std::string(ModelKindName(snapshot->kind())) +
                 " has no equations to export; code export covers sindy and ls models (use "
                 "predict to evaluate this one)");
  }
  ModelCodeInfo info;
  info.version = snapshot->version;
  if (const auto& ensemble = session->config().model.ensemble) {
    info.aggregate = EnsembleAggregateName(ensemble->aggregate);
  }
  ApiResponse r;
  r.text = sparse ? ExportModelCode(*sparse, info, *lang) : ExportModelCode(*mass, info, *lang);
  r.content_type = "text/plain; charset=utf-8";
  return r;
}

ApiResponse Api::GetPolicy(const std::string& tenant, const std::string& id, bool weights) const {
  auto session = Get(tenant, id);
  const SessionConfig& config = session->config();
  if (config.agent.kind != AgentKind::kDyna) {
    ThrowInvalid(std::string("this session's agent.kind is ") + AgentKindName(config.agent.kind) +
                 ", which trains no policy; GET .../policy applies to agent.kind dyna");
  }
  const PolicyPtr policy = session->policy();
  if (!policy) {
    throw Error(ErrorCode::kNotReady,
                "this session has no trained policy yet; a policy is trained after each fitted "
                "model (push transitions and refit first; with agent.policy.train background, "
                "ask again once it is trained)");
  }
  return Ok(PolicySnapshotToJson(*policy, config, weights));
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

ApiResponse Api::Linearize(const std::string& tenant, const std::string& id,
                           const json& body) const {
  auto session = Get(tenant, id);
  const SessionConfig& config = session->config();
  const LinearizeRequest req = ParseLinearizeRequest(body, config);
  const SnapshotPtr snapshot = ModelToLinearize(*session, "linearize");
  const ComputeScheduler::Turn turn = session->Compute();
  const ModelPtr model = snapshot->dynamics();
  const ControlProblem problem = config.Problem();
  const PointLinearization p = LinearizeAt(*model, config, problem, req.x, req.u, req.t);
  json out = LinearizationToJson(p.a, p.b, p.step);
  out["model_version"] = snapshot->version;
  if (req.members) {
    json list = json::array();
    for (int m = 0; m < model->ensemble_size(); ++m) {
      const PointLinearization pm =
          LinearizeAt(model->member(m), config, problem, req.x, req.u, req.t);
      list.push_back(LinearizationToJson(pm.a, pm.b, pm.step));
    }
    out["members"] = std::move(list);
  }
  return Ok(std::move(out));
}

ApiResponse Api::Lqr(const std::string& tenant, const std::string& id, const json& body) const {
  auto session = Get(tenant, id);
  const SessionConfig& config = session->config();
  const LqrRequest req = ParseLqrRequest(body, config);
  const SnapshotPtr snapshot = ModelToLinearize(*session, "compute an LQR with");
  const ComputeScheduler::Turn turn = session->Compute();
  const ControlProblem problem = config.Problem();
  const PointLinearization p =
      LinearizeAt(*snapshot->dynamics(), config, problem, req.x, req.u, req.t);
  CostDerivatives cost;
  problem.cost.Derivatives(req.x, req.u, req.t, &cost);
  const Eigen::MatrixXd q = req.q.value_or(cost.lxx);
  const Eigen::MatrixXd r = req.r.value_or(cost.luu);
  if (!req.r) {
    // luu is diagonal: 2·Σ weights of each action's terms.
    for (int j = 0; j < config.action_dim(); ++j) {
      if (!(r(j, j) > 0.0)) {
        ThrowInvalid("cost has no action term with a positive weight for '" +
                     config.action_names[static_cast<size_t>(j)] +
                     "', so the default R (the stage cost's Gauss-Newton Hessian in the actions) "
                     "is not positive definite; add such a term to cost.terms or give R");
      }
    }
  }
  const LqrResult lqr = SolveDiscreteLqr(p.step.a, p.step.b, q, r);
  json out = LqrResultToJson(lqr, q, r);
  out["model_version"] = snapshot->version;
  return Ok(std::move(out));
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
