#include "codec/request_codec.hpp"

#include <cmath>
#include <complex>

#include "codec/json_read.hpp"
#include "limits/budget.hpp"

namespace sindyrl {

using namespace codec;  // NOLINT: the readers of this file's own layer

namespace {

void ParseOneTransition(const json& v, const std::string& path, const SessionConfig& c,
                        TransitionsRequest* out) {
  Fields f(v, path, {"x", "u", "x_next", "t"});
  Transition tr;
  tr.x = Vector(f.Need("x"), f.Path("x"), c.state_dim(), "state");
  tr.u = Vector(f.Need("u"), f.Path("u"), c.action_dim(), "action");
  tr.x_next = Vector(f.Need("x_next"), f.Path("x_next"), c.state_dim(), "state");
  const json* t = f.Find("t");
  if (t) tr.t = Number(*t, f.Path("t"));
  out->batch.push_back(std::move(tr));
  out->has_t.push_back(t != nullptr);
}

void ParseActOptions(const Fields& f, const SessionConfig& c, ActOptions* options) {
  if (const json* x = f.Find("return_plan")) options->return_plan = Bool(*x, f.Path("return_plan"));
  if (const json* x = f.Find("explore")) options->explore = Bool(*x, f.Path("explore"));
  if (const json* x = f.Find("greedy")) options->greedy = Bool(*x, f.Path("greedy"));
  if (options->explore && c.agent.kind == AgentKind::kDqn) {
    ThrowInvalid(f.Path("explore") +
                 " applies to agent.kind mbrl only; a dqn agent explores ε-greedily on its own "
                 "(greedy: true asks for its policy's action)");
  }
}

void AddActResult(const ActResult& r, json* out) {
  (*out)["u"] = VectorToJson(r.u);
  (*out)["source"] = r.source;
  (*out)["model_version"] = r.model_version;
  // dyna: which trained policy answered (GET .../policy reports it).
  if (r.source == "policy" && r.policy_version > 0) (*out)["policy_version"] = r.policy_version;
  (*out)["expected_cost"] = r.expected_cost ? FiniteOrNull(*r.expected_cost) : json(nullptr);
  if (r.plan.rows() > 0) (*out)["plan"] = MatrixToJson(r.plan);
  if (r.states.rows() > 0) (*out)["states"] = MatrixToJson(r.states);
  if (!r.gains.empty()) {
    json gains = json::array();
    for (const Eigen::MatrixXd& k : r.gains) gains.push_back(MatrixToJson(k));
    (*out)["gains"] = std::move(gains);
  }
}

// n × n numbers as rows; `what` names the session's dimension ("state").
Eigen::MatrixXd SquareMatrix(const json& v, const std::string& field, Eigen::Index n,
                             const char* what) {
  const json& rows = Array(v, field);
  if (static_cast<Eigen::Index>(rows.size()) != n) {
    ThrowInvalid(field + " has " + std::to_string(rows.size()) + " rows; this session's " + what +
                 " has " + std::to_string(n) + ", so it needs " + std::to_string(n) + " rows of " +
                 std::to_string(n));
  }
  Eigen::MatrixXd m(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    m.row(i) = Vector(rows[static_cast<size_t>(i)], At(field, static_cast<size_t>(i)), n, what)
                   .transpose();
  }
  return m;
}

json VectorJson(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

}  // namespace

TransitionsRequest ParseTransitionsRequest(const json& body, const SessionConfig& c) {
  Fields f(body, "", {"transitions"});
  const json& list = Array(f.Need("transitions"), "transitions");
  if (list.empty()) ThrowInvalid("transitions must hold at least one transition");
  TransitionsRequest out;
  out.batch.reserve(list.size());
  for (size_t i = 0; i < list.size(); ++i) {
    ParseOneTransition(list[i], At("transitions", i), c, &out);
  }
  return out;
}

json PushResultToJson(const PushResult& r) {
  return {{"accepted", r.accepted},
          {"buffer_size", r.buffer_size},
          {"model_version", r.model_version},
          {"refit", r.refit}};
}

RefitRequest ParseRefitRequest(const json& body) {
  Fields f(body, "", {"window", "ensemble"});
  RefitRequest r;
  if (const json* w = f.Find("window")) {
    const int64_t window = Integer(*w, "window");
    if (window < 0 || window > kMaxBufferCapacity) {
      ThrowInvalid("window " + IntegerRange(0, kMaxBufferCapacity) + ", got " + Shown(*w));
    }
    r.window = window;
  }
  if (const json* e = f.Find("ensemble")) {
    Fields ef(*e, "ensemble", {"rows", "features"});
    EnsembleDraws d;
    if (const json* rows = ef.Find("rows")) {
      Array(*rows, "ensemble.rows");
      for (size_t m = 0; m < rows->size(); ++m) {
        const std::string path = At("ensemble.rows", m);
        std::vector<int64_t> list;
        for (size_t i = 0; i < Array((*rows)[m], path).size(); ++i) {
          list.push_back(Integer((*rows)[m][i], At(path, i)));
        }
        d.rows.push_back(std::move(list));
      }
    }
    if (const json* features = ef.Find("features")) {
      Array(*features, "ensemble.features");
      for (size_t m = 0; m < features->size(); ++m) {
        const std::string path = At("ensemble.features", m);
        std::vector<int> list;
        for (size_t i = 0; i < Array((*features)[m], path).size(); ++i) {
          list.push_back(IntegerInt((*features)[m][i], At(path, i)));
        }
        d.features.push_back(std::move(list));
      }
    }
    r.draws = std::move(d);
  }
  return r;
}

ActRequest ParseActRequest(const json& body, const SessionConfig& c) {
  Fields f(body, "", {"x", "t", "return_plan", "explore", "greedy"});
  ActRequest r;
  r.x = Vector(f.Need("x"), "x", c.state_dim(), "state");
  if (const json* t = f.Find("t")) r.t = Number(*t, "t");
  ParseActOptions(f, c, &r.options);
  return r;
}

json ActResultToJson(const ActResult& r) {
  json out = json::object();
  AddActResult(r, &out);
  return out;
}

PredictRequest ParsePredictRequest(const json& body, const SessionConfig& c) {
  Fields f(body, "", {"x", "u", "t"});
  PredictRequest r;
  r.x = Vector(f.Need("x"), "x", c.state_dim(), "state");
  const json& u = Array(f.Need("u"), "u");
  if (u.empty()) ThrowInvalid("u must hold at least one action");
  if (static_cast<int64_t>(u.size()) > kMaxPredictSteps) {
    ThrowInvalid("u has " + std::to_string(u.size()) + " actions; at most " +
                 std::to_string(kMaxPredictSteps) + " are supported");
  }
  r.u.resize(static_cast<Eigen::Index>(u.size()), c.action_dim());
  for (size_t k = 0; k < u.size(); ++k) {
    r.u.row(static_cast<Eigen::Index>(k)) =
        Vector(u[k], At("u", k), c.action_dim(), "action").transpose();
  }
  if (const json* t = f.Find("t")) r.t = Number(*t, "t");
  return r;
}

json StatesToJson(const Eigen::MatrixXd& states) { return {{"states", MatrixToJson(states)}}; }

LinearizeRequest ParseLinearizeRequest(const json& body, const SessionConfig& c) {
  Fields f(body, "", {"x", "u", "t", "members"});
  LinearizeRequest r;
  r.x = Vector(f.Need("x"), "x", c.state_dim(), "state");
  r.u = Vector(f.Need("u"), "u", c.action_dim(), "action");
  if (const json* t = f.Find("t")) r.t = Number(*t, "t");
  if (const json* m = f.Find("members")) r.members = Bool(*m, "members");
  if (r.members && !c.model.ensemble) {
    ThrowInvalid("members applies to an ensemble; this session's model has no model.ensemble");
  }
  return r;
}

json LinearizationToJson(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                         const StepLinearization& step) {
  return {{"A", MatrixToJson(a)},
          {"B", MatrixToJson(b)},
          {"A_d", MatrixToJson(step.a)},
          {"B_d", MatrixToJson(step.b)}};
}

LqrRequest ParseLqrRequest(const json& body, const SessionConfig& c) {
  Fields f(body, "", {"x", "u", "t", "Q", "R"});
  LqrRequest r;
  r.x = Vector(f.Need("x"), "x", c.state_dim(), "state");
  r.u = Vector(f.Need("u"), "u", c.action_dim(), "action");
  if (const json* t = f.Find("t")) r.t = Number(*t, "t");
  if (const json* q = f.Find("Q")) {
    r.q = SquareMatrix(*q, "Q", c.state_dim(), "state");
    if (const Issue issue = CheckWeightMatrix(*r.q, "Q", false)) ThrowInvalid(issue->Sentence());
  }
  if (const json* m = f.Find("R")) {
    r.r = SquareMatrix(*m, "R", c.action_dim(), "action");
    if (const Issue issue = CheckWeightMatrix(*r.r, "R", true)) ThrowInvalid(issue->Sentence());
  }
  return r;
}

json LqrResultToJson(const LqrResult& result, const Eigen::MatrixXd& q, const Eigen::MatrixXd& r) {
  json eigenvalues = json::array();
  for (Eigen::Index i = 0; i < result.closed_loop_eigenvalues.size(); ++i) {
    const std::complex<double> l = result.closed_loop_eigenvalues(i);
    eigenvalues.push_back({FiniteOrNull(l.real()), FiniteOrNull(l.imag())});
  }
  return {{"K", MatrixToJson(result.k)},
          {"P", MatrixToJson(result.p)},
          {"Q", MatrixToJson(q)},
          {"R", MatrixToJson(r)},
          {"closed_loop_eigenvalues", std::move(eigenvalues)},
          {"spectral_radius", FiniteOrNull(result.spectral_radius)}};
}

StepRequest ParseStepRequest(const json& body, const SessionConfig& c) {
  Fields f(body, "", {"transition", "t", "return_plan", "explore", "greedy"});
  StepRequest r;
  ParseOneTransition(f.Need("transition"), "transition", c, &r.transition);
  if (const json* t = f.Find("t")) {
    r.t = Number(*t, "t");
  } else if (r.transition.has_t[0]) {
    r.t = r.transition.batch[0].t + c.dt;  // the time of x_next
    // Found by the fuzzer: checked here, before the transition is stored, not by act after.
    if (!std::isfinite(r.t)) ThrowInvalid("transition.t + dt is not finite; give t");
  } else {
    ThrowInvalid("t is required when transition.t is not given");
  }
  ParseActOptions(f, c, &r.options);
  return r;
}

json StepResultToJson(const PushResult& push, const ActResult& act) {
  json out = PushResultToJson(push);
  AddActResult(act, &out);
  return out;
}

json TransitionPageToJson(const TransitionPage& page) {
  json list = json::array();
  for (const Transition& tr : page.transitions) {
    list.push_back({{"x", VectorJson(tr.x)},
                    {"u", VectorJson(tr.u)},
                    {"x_next", VectorJson(tr.x_next)},
                    {"t", tr.t}});
  }
  return {{"transitions", std::move(list)},
          {"start", page.start},
          {"buffer_size", page.buffer_size},
          {"total_pushed", page.total_pushed}};
}

}  // namespace sindyrl
