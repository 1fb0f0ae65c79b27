#include "codec/session_config_codec.hpp"

#include <algorithm>

#include "codec/json_read.hpp"
#include "codec/kind_codecs.hpp"
#include "codec/planner_codec.hpp"
#include "library/feature_library.hpp"
#include "limits/budget.hpp"

namespace sindyrl {

using namespace codec;  // NOLINT: the readers of this file's own layer

namespace {

// Reading one configuration: the body (for the values the messages quote) and where it came
// from (a request's lists are bounded before they are read).
struct Reader {
  const json& body;
  bool request;
};

std::vector<std::string> Names(const json& v, const std::string& field, const Reader& r) {
  Array(v, field);
  if (r.request && v.size() > static_cast<size_t>(kMaxVariables)) {
    ThrowInvalid("the number of " + field + " is " + std::to_string(v.size()) + "; at most " +
                 std::to_string(kMaxVariables) + " are supported");
  }
  std::vector<std::string> out;
  for (size_t i = 0; i < v.size(); ++i) out.push_back(String(v[i], At(field, i)));
  return out;
}

int IndexOf(const std::vector<std::string>& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

int StateIndex(const json& v, const std::string& field, const SessionConfig& c) {
  const std::string name = String(v, field);
  const int i = IndexOf(c.state_names, name);
  if (i < 0)
    ThrowInvalid(field + " ('" + ShownText(name, kShownName) + "') is not one of state_names");
  return i;
}

AnglePair ParseAnglePair(const json& v, const std::string& path, const SessionConfig& c) {
  Fields f(v, path, {"cos", "sin"});
  AnglePair p;
  p.cos_index = StateIndex(f.Need("cos"), f.Path("cos"), c);
  p.sin_index = StateIndex(f.Need("sin"), f.Path("sin"), c);
  return p;
}

// model.mechanics: coordinates are state names or angle pairs, velocities state names.
Mechanics ParseMechanics(const json& v, const Reader& r, const SessionConfig& c) {
  Fields f(v, "model.mechanics", {"coordinates", "velocities"});
  Mechanics m;
  const std::string cpath = f.Path("coordinates"), vpath = f.Path("velocities");
  const json& coordinates = Array(f.Need("coordinates"), cpath);
  const json& velocities = Array(f.Need("velocities"), vpath);
  for (const json* list : {&coordinates, &velocities}) {
    if (r.request && list->size() > static_cast<size_t>(kMaxVariables)) {
      ThrowInvalid((list == &coordinates ? cpath : vpath) + " has more than " +
                   std::to_string(kMaxVariables) + " entries");
    }
  }
  for (size_t i = 0; i < coordinates.size(); ++i) {
    const json& e = coordinates[i];
    const std::string path = At(cpath, i);
    if (e.is_string()) {
      m.coordinates.push_back(Coordinate{StateIndex(e, path, c), std::nullopt});
    } else if (e.is_object()) {
      m.coordinates.push_back(Coordinate{-1, ParseAnglePair(e, path, c)});
    } else {
      ThrowInvalid(path +
                   " must be a state name or an angle pair {\"cos\": ..., \"sin\": ...}, "
                   "not " +
                   std::string(TypeName(e)));
    }
  }
  for (size_t i = 0; i < velocities.size(); ++i) {
    m.velocities.push_back(StateIndex(velocities[i], At(vpath, i), c));
  }
  return m;
}

json MechanicsToJson(const Mechanics& m, const SessionConfig& c) {
  json coordinates = json::array();
  for (const Coordinate& q : m.coordinates) {
    if (q.angle) {
      coordinates.push_back({{"cos", c.state_names[static_cast<size_t>(q.angle->cos_index)]},
                             {"sin", c.state_names[static_cast<size_t>(q.angle->sin_index)]}});
    } else {
      coordinates.push_back(c.state_names[static_cast<size_t>(q.index)]);
    }
  }
  json velocities = json::array();
  for (int v : m.velocities) velocities.push_back(c.state_names[static_cast<size_t>(v)]);
  return {{"coordinates", coordinates}, {"velocities", velocities}};
}

void ParseModel(const json* v, const Reader& r, SessionConfig* c) {
  if (!v) return;
  Fields f(*v, "model", ModelFields());
  if (const json* k = f.Find("kind")) {
    const std::optional<ModelKind> kind = ParseModelKind(String(*k, "model.kind"));
    if (!kind) ThrowInvalid("model.kind must be " + ModelKindList() + ", got " + Shown(*k));
    c->model.kind = *kind;
  }
  // The form and the mechanics first: they decide whether a library applies.
  if (const json* x = f.Find("form")) {
    const std::optional<ModelForm> form = ParseModelForm(String(*x, "model.form"));
    if (!form) ThrowInvalid("model.form must be " + ModelFormList() + ", got " + Shown(*x));
    c->model.form = *form;
  }
  if (const json* x = f.Find("mechanics")) c->model.mechanics = ParseMechanics(*x, r, *c);
  switch (c->model.kind) {
    case ModelKind::kSindy:
    case ModelKind::kLs:
      ReadSparseModel(*v, r.request, &c->model);
      return;
    case ModelKind::kNn:
      ReadNnModel(*v, r.request, &c->model);
      return;
  }
}

// The agent decides which other fields are used, so it is read first.
void ParseAgent(const json& v, const Reader& r, SessionConfig* c) {
  if (!v.is_object()) ThrowInvalid("agent must be an object, not " + std::string(TypeName(v)));
  if (const auto k = v.find("kind"); k != v.end() && !k->is_null()) {
    const std::optional<AgentKind> kind = ParseAgentKind(String(*k, "agent.kind"));
    if (!kind) ThrowInvalid("agent.kind must be " + AgentKindList() + ", got " + Shown(*k));
    c->agent.kind = *kind;
  }
  switch (c->agent.kind) {
    case AgentKind::kMbrl:
      Fields(v, "agent", {"kind"}, AgentRefusedHint(AgentKind::kMbrl));
      return;
    case AgentKind::kDqn:
      ReadDqnAgent(v, r.request, &c->agent);
      return;
    case AgentKind::kDyna:
      ReadDynaAgent(v, r.request, &c->agent);
      return;
  }
}

void ParsePlanner(const json* v, SessionConfig* c) {
  if (v) ReadPlanner(*v, &c->planner);
}

CostTerm ParseCostTerm(const json& v, const std::string& path, const SessionConfig& c) {
  if (!v.is_object()) ThrowInvalid(path + " must be an object, not " + TypeName(v));
  std::vector<std::string> kinds;
  for (const char* k : {"state", "angle", "action"}) {
    if (v.contains(k)) kinds.emplace_back(k);
  }
  if (kinds.empty()) ThrowInvalid(path + " must have one of state, angle or action");
  if (kinds.size() > 1) {
    ThrowInvalid(path + " has both " + kinds[0] + " and " + kinds[1] + "; a term has one");
  }
  CostTerm t;
  const std::string& kind = kinds[0];
  if (kind == "state") {
    Fields f(v, path, {"state", "target", "reference", "weight"});
    t.index = StateIndex(f.Need("state"), f.Path("state"), c);
    if (f.Has("target") && f.Has("reference")) {
      ThrowInvalid(path + " has both target and reference; give one");
    }
    if (const json* x = f.Find("target")) t.target = Number(*x, f.Path("target"));
    if (const json* r = f.Find("reference")) {
      t.kind = CostTerm::Kind::kStateReference;
      Fields rf(*r, f.Path("reference"), {"sine"});
      Fields s(rf.Need("sine"), rf.Path("sine"), {"amplitude", "period", "phase", "offset"});
      if (const json* x = s.Find("amplitude")) {
        t.reference.amplitude = Number(*x, s.Path("amplitude"));
      }
      if (const json* x = s.Find("period")) t.reference.period = Number(*x, s.Path("period"));
      if (const json* x = s.Find("phase")) t.reference.phase = Number(*x, s.Path("phase"));
      if (const json* x = s.Find("offset")) t.reference.offset = Number(*x, s.Path("offset"));
    } else {
      t.kind = CostTerm::Kind::kState;
    }
    if (const json* w = f.Find("weight")) t.weight = Number(*w, f.Path("weight"));
  } else if (kind == "angle") {
    Fields f(v, path, {"angle", "target", "weight"});
    t.kind = CostTerm::Kind::kAngle;
    const AnglePair p = ParseAnglePair(f.Need("angle"), f.Path("angle"), c);
    t.index = p.cos_index;
    t.sin_index = p.sin_index;
    if (p.cos_index == p.sin_index) {
      ThrowInvalid(f.Path("angle") + ".cos and " + f.Path("angle") + ".sin must differ");
    }
    if (const json* x = f.Find("target")) t.target = Number(*x, f.Path("target"));
    if (const json* w = f.Find("weight")) t.weight = Number(*w, f.Path("weight"));
  } else {
    Fields f(v, path, {"action", "weight"});
    t.kind = CostTerm::Kind::kAction;
    const std::string name = String(f.Need("action"), f.Path("action"));
    t.index = IndexOf(c.action_names, name);
    if (t.index < 0) {
      ThrowInvalid(f.Path("action") + " ('" + ShownText(name, kShownName) +
                   "') is not one of action_names");
    }
    if (const json* w = f.Find("weight")) t.weight = Number(*w, f.Path("weight"));
  }
  return t;
}

Cost ParseCost(const json& v, const Reader& r, const SessionConfig& c) {
  Fields f(v, "cost", {"terms"});
  const json& terms = Array(f.Need("terms"), "cost.terms");
  if (r.request && terms.size() > static_cast<size_t>(kMaxCostTerms)) {
    ThrowInvalid("cost.terms has more than " + std::to_string(kMaxCostTerms) + " terms");
  }
  std::vector<CostTerm> out;
  for (size_t i = 0; i < terms.size(); ++i) {
    out.push_back(ParseCostTerm(terms[i], At("cost.terms", i), c));
  }
  return Cost(std::move(out));
}

json CostTermToJson(const CostTerm& t, const SessionConfig& c) {
  switch (t.kind) {
    case CostTerm::Kind::kState:
      return {{"state", c.state_names[t.index]}, {"target", t.target}, {"weight", t.weight}};
    case CostTerm::Kind::kStateReference:
      return {{"state", c.state_names[t.index]},
              {"reference",
               {{"sine",
                 {{"amplitude", t.reference.amplitude},
                  {"period", t.reference.period},
                  {"phase", t.reference.phase},
                  {"offset", t.reference.offset}}}}},
              {"weight", t.weight}};
    case CostTerm::Kind::kAngle:
      return {{"angle", {{"cos", c.state_names[t.index]}, {"sin", c.state_names[t.sin_index]}}},
              {"target", t.target},
              {"weight", t.weight}};
    case CostTerm::Kind::kAction:
      return {{"action", c.action_names[t.index]}, {"weight", t.weight}};
  }
  return json::object();
}

json ModelOptionsToJson(const SessionConfig& c) {
  switch (c.model.kind) {
    case ModelKind::kSindy:
    case ModelKind::kLs: {
      json out = SparseModelOptionsToJson(c);
      if (c.model.form == ModelForm::kMassMatrix) {
        out["mechanics"] = MechanicsToJson(c.model.mechanics, c);
      }
      return out;
    }
    case ModelKind::kNn:
      return NnModelOptionsToJson(c.model);
  }
  return json::object();
}

json AgentOptionsToJson(const SessionConfig& c) {
  const AgentOptions& a = c.agent;
  switch (a.kind) {
    case AgentKind::kMbrl:
      return {{"kind", AgentKindName(a.kind)}};
    case AgentKind::kDqn:
      return DqnAgentOptionsToJson(a);
    case AgentKind::kDyna:
      return DynaAgentOptionsToJson(a, c);
  }
  return json::object();
}

// The sparse policy's library is built only after a training, where a bad term could only
// leave the distillation empty: its terms are checked now, over the state names.
void CheckPolicyLibrary(const SessionConfig& c, const json& body) {
  const LibraryOptions& lib = c.agent.dyna.sparse.library;
  // Past the supported size only a stored configuration gets here; it was checked when made.
  if (lib.CountFeatures(c.state_dim()) > kMaxFeatures) return;
  try {
    FeatureLibrary(lib, c.state_names, c.angles);
  } catch (const FieldError& e) {
    ThrowIssue(e.issue().Under("agent.policy.sparse.library"), body);
  }
}

}  // namespace

SessionConfig ParseSessionConfig(const json& body, ConfigSource source) {
  const Reader r{body, source == ConfigSource::kRequest};
  Fields f(body, "",
           {"name", "state_names", "action_names", "dt", "action_bounds", "angles", "model",
            "buffer", "refit", "planner", "cost", "agent", "history_limit"});
  SessionConfig c;
  if (const json* a = f.Find("agent")) ParseAgent(*a, r, &c);
  if (const json* n = f.Find("name")) c.name = String(*n, "name");
  c.state_names = Names(f.Need("state_names"), "state_names", r);
  c.action_names = Names(f.Need("action_names"), "action_names", r);
  // Names are resolved to indices below (cost terms, angle pairs): they must be valid first.
  if (const Issue issue = c.ValidateNames()) ThrowIssue(*issue, body);
  c.dt = Number(f.Need("dt"), "dt");
  {
    Fields b(f.Need("action_bounds"), "action_bounds", {"low", "high"});
    c.u_low = Vector(b.Need("low"), "action_bounds.low", c.action_dim(), "action");
    c.u_high = Vector(b.Need("high"), "action_bounds.high", c.action_dim(), "action");
  }
  if (const json* a = f.Find("angles")) {
    Array(*a, "angles");
    for (size_t i = 0; i < a->size(); ++i) {
      c.angles.push_back(ParseAnglePair((*a)[i], At("angles", i), c));
    }
  }
  ParseModel(f.Find("model"), r, &c);
  if (const json* b = f.Find("buffer")) {
    Fields bf(*b, "buffer", {"capacity"});
    if (const json* x = bf.Find("capacity")) c.buffer_capacity = Integer(*x, "buffer.capacity");
  }
  if (const json* rf_json = f.Find("refit")) {
    Fields rf(*rf_json, "refit", {"every", "window", "min_samples", "half_life"});
    if (const json* x = rf.Find("half_life")) c.refit.half_life = Number(*x, "refit.half_life");
    if (const json* x = rf.Find("every")) c.refit.every = Integer(*x, "refit.every");
    if (const json* x = rf.Find("window")) c.refit.window = Integer(*x, "refit.window");
    if (const json* x = rf.Find("min_samples")) {
      c.refit.min_samples = Integer(*x, "refit.min_samples");
    }
  }
  ParsePlanner(f.Find("planner"), &c);
  if (const json* h = f.Find("history_limit")) c.history_limit = IntegerInt(*h, "history_limit");
  c.cost = ParseCost(f.Need("cost"), r, c);
  if (const Issue issue = c.Validate()) ThrowIssue(*issue, body);
  if (r.request) CheckSupported(c);
  if (c.agent.kind == AgentKind::kDyna) CheckPolicyLibrary(c, body);
  return c;
}

json SessionConfigToJson(const SessionConfig& c) {
  json out;
  out["name"] = c.name;
  out["state_names"] = c.state_names;
  out["action_names"] = c.action_names;
  out["dt"] = c.dt;
  out["action_bounds"] = {{"low", VectorToJson(c.u_low)}, {"high", VectorToJson(c.u_high)}};
  out["angles"] = json::array();
  for (const AnglePair& p : c.angles) {
    out["angles"].push_back(
        {{"cos", c.state_names[p.cos_index]}, {"sin", c.state_names[p.sin_index]}});
  }
  out["model"] = ModelOptionsToJson(c);
  out["buffer"] = {{"capacity", c.buffer_capacity}};
  out["refit"] = {
      {"every", c.refit.every}, {"window", c.refit.window}, {"min_samples", c.refit.min_samples}};
  if (c.refit.half_life) out["refit"]["half_life"] = *c.refit.half_life;
  PlannerJsonStyle style;
  style.uncertainty = c.model.ensemble.has_value();
  out["planner"] = PlannerToJson(c.planner, style);
  json terms = json::array();
  for (const CostTerm& t : c.cost.terms()) terms.push_back(CostTermToJson(t, c));
  out["cost"] = {{"terms", terms}};
  out["agent"] = AgentOptionsToJson(c);
  out["history_limit"] = c.history_limit;
  return out;
}

}  // namespace sindyrl
