#include "config_json.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <initializer_list>
#include <limits>
#include <set>

#include "core/error.hpp"

namespace sindyrl {
namespace {

using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// Reading JSON with paths in every message.

std::string Join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string At(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

const char* TypeName(const json& v) {
  switch (v.type()) {
    case json::value_t::object:
      return "an object";
    case json::value_t::array:
      return "an array";
    case json::value_t::string:
      return "a string";
    case json::value_t::boolean:
      return "a boolean";
    case json::value_t::null:
      return "null";
    default:
      return "a number";
  }
}

// The value as the client wrote it, shortened for a message.
std::string Shown(const json& v) {
  std::string s = v.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

// An object's fields: refuses a non-object and any key not in `allowed`. A null value counts
// as an absent field.
class Fields {
 public:
  Fields(const json& v, std::string path, std::initializer_list<const char*> allowed,
         const char* hint = "")
      : v_(v), path_(std::move(path)) {
    if (!v.is_object()) {
      ThrowInvalid((path_.empty() ? std::string("the body") : path_) + " must be an object, not " +
                   TypeName(v));
    }
    for (const auto& [key, value] : v.items()) {
      const bool known =
          std::any_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; });
      if (!known) {
        std::string shown = key.size() > 40 ? key.substr(0, 37) + "..." : key;
        ThrowInvalid(Join(path_, shown) + " is not a known field" + hint);
      }
    }
  }

  const json* Find(const char* key) const {
    const auto it = v_.find(key);
    if (it == v_.end() || it->is_null()) return nullptr;
    return &*it;
  }
  const json& Need(const char* key) const {
    const json* v = Find(key);
    if (!v) ThrowInvalid(Path(key) + " is required");
    return *v;
  }
  bool Has(const char* key) const { return Find(key) != nullptr; }
  std::string Path(const char* key) const { return Join(path_, key); }

 private:
  const json& v_;
  std::string path_;
};

double Number(const json& v, const std::string& field) {
  if (!v.is_number()) ThrowInvalid(field + " must be a number, not " + TypeName(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) ThrowInvalid(field + " must be a finite number");
  return d;
}

// An integer in [lo, hi]; an integral float (3.0) is accepted, 3.7 is not.
int64_t Integer(const json& v, const std::string& field, int64_t lo, int64_t hi) {
  const std::string range = " from " + std::to_string(lo) + " to " + std::to_string(hi);
  if (!v.is_number()) ThrowInvalid(field + " must be an integer" + range + ", not " + TypeName(v));
  int64_t n = 0;
  if (v.is_number_unsigned()) {
    const uint64_t u = v.get<uint64_t>();
    if (hi < 0 || u > static_cast<uint64_t>(hi))
      ThrowInvalid(field + " must be an integer" + range + ", got " + Shown(v));
    n = static_cast<int64_t>(u);
  } else if (v.is_number_integer()) {
    n = v.get<int64_t>();
  } else {
    const double d = v.get<double>();
    if (!std::isfinite(d) || std::floor(d) != d || std::fabs(d) > 9007199254740992.0) {
      ThrowInvalid(field + " must be an integer" + range + ", got " + Shown(v));
    }
    n = static_cast<int64_t>(d);
  }
  if (n < lo || n > hi) ThrowInvalid(field + " must be an integer" + range + ", got " + Shown(v));
  return n;
}

int IntegerInt(const json& v, const std::string& field) {
  return static_cast<int>(
      Integer(v, field, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
}

uint64_t Unsigned(const json& v, const std::string& field) {
  const std::string range = " from 0 to 18446744073709551615";
  if (v.is_number_unsigned()) return v.get<uint64_t>();
  if (v.is_number_integer())
    ThrowInvalid(field + " must be an integer" + range + ", got " + Shown(v));
  return static_cast<uint64_t>(Integer(v, field, 0, int64_t{1} << 53));
}

bool Bool(const json& v, const std::string& field) {
  if (!v.is_boolean()) ThrowInvalid(field + " must be true or false, not " + TypeName(v));
  return v.get<bool>();
}

std::string String(const json& v, const std::string& field) {
  if (!v.is_string()) ThrowInvalid(field + " must be a string, not " + TypeName(v));
  return v.get<std::string>();
}

const json& Array(const json& v, const std::string& field) {
  if (!v.is_array()) ThrowInvalid(field + " must be an array, not " + TypeName(v));
  return v;
}

// `n` finite numbers; `what` names the session's dimension in the message ("state").
Eigen::VectorXd Vector(const json& v, const std::string& field, Eigen::Index n, const char* what) {
  Array(v, field);
  if (static_cast<Eigen::Index>(v.size()) != n) {
    ThrowInvalid(field + " has " + std::to_string(v.size()) + " values; this session's " + what +
                 " has " + std::to_string(n));
  }
  Eigen::VectorXd out(n);
  for (Eigen::Index i = 0; i < n; ++i) out(i) = Number(v[i], At(field, i));
  return out;
}

// Names: identifiers, so that they read unambiguously in library terms and equations.
std::string Name(const json& v, const std::string& field) {
  const std::string s = String(v, field);
  if (s.empty()) ThrowInvalid(field + " must not be empty");
  if (s.size() > 64) ThrowInvalid(field + " is longer than 64 characters");
  const auto ident = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  if (std::isdigit(static_cast<unsigned char>(s[0])) || !std::all_of(s.begin(), s.end(), ident)) {
    ThrowInvalid(field + " ('" + s +
                 "') must be a name of letters, digits and '_' that does not start with a digit");
  }
  return s;
}

std::vector<std::string> Names(const json& v, const std::string& field) {
  Array(v, field);
  if (v.empty()) ThrowInvalid(field + " must name at least one component");
  if (v.size() > kMaxVariables) {
    ThrowInvalid(field + " has " + std::to_string(v.size()) + " names; at most " +
                 std::to_string(kMaxVariables) + " are supported");
  }
  std::vector<std::string> out;
  for (size_t i = 0; i < v.size(); ++i) out.push_back(Name(v[i], At(field, i)));
  return out;
}

int IndexOf(const std::vector<std::string>& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

int StateIndex(const json& v, const std::string& field, const SessionConfig& c) {
  const std::string name = String(v, field);
  const int i = IndexOf(c.state_names, name);
  if (i < 0) ThrowInvalid(field + " ('" + name + "') is not one of state_names");
  return i;
}

void CheckValid(const std::string& message) {
  if (!message.empty()) ThrowInvalid(message);
}

// ---------------------------------------------------------------------------------------------
// Session configuration sections.

AnglePair ParseAnglePair(const json& v, const std::string& path, const SessionConfig& c) {
  Fields f(v, path, {"cos", "sin"});
  AnglePair p;
  p.cos_index = StateIndex(f.Need("cos"), f.Path("cos"), c);
  p.sin_index = StateIndex(f.Need("sin"), f.Path("sin"), c);
  if (p.cos_index == p.sin_index) ThrowInvalid(path + ".cos and " + path + ".sin must differ");
  return p;
}

// C(n + d, d) and friends, as a double so huge libraries are refused before they are built.
double PolynomialTermCount(int variables, int degree, bool include_bias) {
  double count = 0.0;
  for (int d = include_bias ? 0 : 1; d <= degree; ++d) {
    double c = 1.0;  // combinations with replacement of `variables` taken d at a time
    for (int k = 1; k <= d; ++k) c = c * (variables + k - 1) / k;
    count += c;
  }
  return count;
}

void ParseModel(const json* v, SessionConfig* c) {
  ModelOptions& m = c->model;
  if (!v) return;
  Fields f(*v, "model", {"kind", "library", "optimizer"});
  if (const json* k = f.Find("kind")) {
    const std::string kind = String(*k, "model.kind");
    if (kind == "nn") ThrowInvalid("model.kind nn is not supported yet; use sindy or ls");
    if (kind != "sindy" && kind != "ls") {
      ThrowInvalid("model.kind must be sindy or ls, got " + Shown(*k));
    }
    m.kind = kind;
  }
  if (const json* lib = f.Find("library")) {
    Fields l(*lib, "model.library", {"polynomial_degree", "include_bias", "terms"});
    if (const json* d = l.Find("polynomial_degree")) {
      m.library.polynomial_degree = IntegerInt(*d, l.Path("polynomial_degree"));
    }
    if (const json* b = l.Find("include_bias"))
      m.library.include_bias = Bool(*b, l.Path("include_bias"));
    if (const json* t = l.Find("terms")) {
      Array(*t, l.Path("terms"));
      if (t->size() > kMaxFeatures) {
        ThrowInvalid("model.library.terms has " + std::to_string(t->size()) + " terms; at most " +
                     std::to_string(kMaxFeatures) + " are supported");
      }
      for (size_t i = 0; i < t->size(); ++i) {
        m.library.terms.push_back(String((*t)[i], At(l.Path("terms"), i)));
      }
    }
    CheckValid(m.library.Validate());
  }
  if (const json* o = f.Find("optimizer")) {
    if (m.kind == "ls") {
      Fields opt(*o, "model.optimizer", {"alpha"}, " for model.kind ls (it takes only alpha)");
      if (const json* a = opt.Find("alpha")) m.ridge.alpha = Number(*a, opt.Path("alpha"));
    } else {
      Fields opt(*o, "model.optimizer",
                 {"threshold", "alpha", "max_iter", "normalize_columns", "unbias"});
      StlsqOptions& s = m.stlsq;
      if (const json* x = opt.Find("threshold")) s.threshold = Number(*x, opt.Path("threshold"));
      if (const json* x = opt.Find("alpha")) s.alpha = Number(*x, opt.Path("alpha"));
      if (const json* x = opt.Find("max_iter")) s.max_iter = IntegerInt(*x, opt.Path("max_iter"));
      if (const json* x = opt.Find("normalize_columns")) {
        s.normalize_columns = Bool(*x, opt.Path("normalize_columns"));
      }
      if (const json* x = opt.Find("unbias")) s.unbias = Bool(*x, opt.Path("unbias"));
    }
  }
  CheckValid(m.kind == "ls" ? m.ridge.Validate() : m.stlsq.Validate());
}

// Builds the library once, so a bad term or an oversized library is refused at creation.
int CheckLibrary(const SessionConfig& c) {
  const LibraryOptions& lib = c.model.library;
  std::optional<int> degree = lib.polynomial_degree;
  if (!degree && lib.terms.empty()) degree = 2;
  const int variables = c.state_dim() + c.action_dim();
  const double count = (degree ? PolynomialTermCount(variables, *degree, lib.include_bias) : 0.0) +
                       static_cast<double>(lib.terms.size());
  if (count > kMaxFeatures) {
    ThrowInvalid("model.library gives " + std::to_string(static_cast<long long>(count)) +
                 " features over " + std::to_string(variables) + " variables; at most " +
                 std::to_string(kMaxFeatures) + " are supported (lower polynomial_degree)");
  }
  return FeatureLibrary(lib, c.variable_names()).size();
}

void ParsePlanner(const json* v, SessionConfig* c) {
  PlannerOptions& p = c->planner;
  if (v) {
    Fields kinds(*v, "planner",
                 {"kind", "horizon", "population", "seed", "iterations", "elites", "alpha",
                  "init_std", "min_std"});
    if (const json* k = kinds.Find("kind")) {
      const std::string kind = String(*k, "planner.kind");
      if (kind == "cem") {
        p.kind = PlannerOptions::Kind::kCem;
      } else if (kind != "random_shooting") {
        ThrowInvalid("planner.kind must be random_shooting or cem, got " + Shown(*k));
      }
    }
    const bool cem = p.kind == PlannerOptions::Kind::kCem;
    const Fields f = cem ? Fields(*v, "planner",
                                  {"kind", "horizon", "population", "seed", "iterations", "elites",
                                   "alpha", "init_std", "min_std"})
                         : Fields(*v, "planner", {"kind", "horizon", "population", "seed"},
                                  " for planner.kind random_shooting (only cem takes it)");
    if (const json* x = f.Find("horizon")) p.horizon = IntegerInt(*x, f.Path("horizon"));
    if (const json* x = f.Find("population")) p.population = IntegerInt(*x, f.Path("population"));
    if (const json* x = f.Find("seed")) p.seed = Unsigned(*x, f.Path("seed"));
    if (cem) {
      if (const json* x = f.Find("iterations")) p.iterations = IntegerInt(*x, f.Path("iterations"));
      if (const json* x = f.Find("elites")) p.elites = IntegerInt(*x, f.Path("elites"));
      if (const json* x = f.Find("alpha")) p.alpha = Number(*x, f.Path("alpha"));
      if (const json* x = f.Find("init_std")) p.init_std = Number(*x, f.Path("init_std"));
      if (const json* x = f.Find("min_std")) p.min_std = Number(*x, f.Path("min_std"));
    }
  }
  CheckValid(p.Validate());
}

void CheckPlanBudget(const SessionConfig& c, int features) {
  const int64_t population = c.planner.population;
  const int64_t work = population * c.planner.horizon;
  if (work > kMaxPlanWork) {
    ThrowInvalid("planner.population × planner.horizon is " + std::to_string(work) + "; at most " +
                 std::to_string(kMaxPlanWork) + " are supported");
  }
  const int64_t feature_work = population * features;
  if (feature_work > kMaxPlanFeatureWork) {
    ThrowInvalid("planner.population × the library's " + std::to_string(features) +
                 " features is " + std::to_string(feature_work) + "; at most " +
                 std::to_string(kMaxPlanFeatureWork) + " are supported");
  }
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
      if (const json* x = s.Find("amplitude"))
        t.reference.amplitude = Number(*x, s.Path("amplitude"));
      if (const json* x = s.Find("period")) t.reference.period = Number(*x, s.Path("period"));
      if (const json* x = s.Find("phase")) t.reference.phase = Number(*x, s.Path("phase"));
      if (const json* x = s.Find("offset")) t.reference.offset = Number(*x, s.Path("offset"));
      if (!(t.reference.period > 0)) ThrowInvalid(s.Path("period") + " must be > 0");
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
    if (const json* x = f.Find("target")) t.target = Number(*x, f.Path("target"));
    if (const json* w = f.Find("weight")) t.weight = Number(*w, f.Path("weight"));
  } else {
    Fields f(v, path, {"action", "weight"});
    t.kind = CostTerm::Kind::kAction;
    const std::string name = String(f.Need("action"), f.Path("action"));
    t.index = IndexOf(c.action_names, name);
    if (t.index < 0)
      ThrowInvalid(f.Path("action") + " ('" + name + "') is not one of action_names");
    if (const json* w = f.Find("weight")) t.weight = Number(*w, f.Path("weight"));
  }
  if (t.weight < 0)
    ThrowInvalid(Join(path, "weight") + " must be >= 0, got " + json(t.weight).dump());
  return t;
}

Cost ParseCost(const json& v, const SessionConfig& c) {
  Fields f(v, "cost", {"terms"});
  const json& terms = Array(f.Need("terms"), "cost.terms");
  if (terms.empty()) ThrowInvalid("cost.terms must hold at least one term");
  if (terms.size() > 256) ThrowInvalid("cost.terms has more than 256 terms");
  std::vector<CostTerm> out;
  for (size_t i = 0; i < terms.size(); ++i)
    out.push_back(ParseCostTerm(terms[i], At("cost.terms", i), c));
  return Cost(std::move(out));
}

// ---------------------------------------------------------------------------------------------
// Writing.

json VectorToJson(const Eigen::VectorXd& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(FiniteOrNull(v(i)));
  return out;
}

json MatrixToJson(const Eigen::MatrixXd& m) {
  json out = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) out.push_back(VectorToJson(m.row(i).transpose()));
  return out;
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

void ParseActOptions(const Fields& f, ActOptions* options, bool* greedy) {
  if (const json* x = f.Find("return_plan")) options->return_plan = Bool(*x, f.Path("return_plan"));
  if (const json* x = f.Find("explore")) options->explore = Bool(*x, f.Path("explore"));
  if (const json* x = f.Find("greedy")) *greedy = Bool(*x, f.Path("greedy"));
}

void AddActResult(const ActResult& r, json* out) {
  (*out)["u"] = VectorToJson(r.u);
  (*out)["source"] = r.source;
  (*out)["model_version"] = r.model_version;
  (*out)["expected_cost"] = r.expected_cost ? FiniteOrNull(*r.expected_cost) : json(nullptr);
  if (r.plan.rows() > 0) (*out)["plan"] = MatrixToJson(r.plan);
}

}  // namespace

json FiniteOrNull(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

SessionConfig ParseSessionConfig(const json& body) {
  Fields f(body, "",
           {"name", "state_names", "action_names", "dt", "action_bounds", "angles", "model",
            "buffer", "refit", "planner", "cost", "agent", "history_limit"});
  SessionConfig c;
  if (const json* a = f.Find("agent")) {
    // The agent decides which other fields apply, so it is read first.
    if (!a->is_object()) ThrowInvalid("agent must be an object, not " + std::string(TypeName(*a)));
    const auto k = a->find("kind");
    if (k != a->end() && *k == "dqn") ThrowInvalid("agent.kind dqn is not supported yet; use mbrl");
    Fields af(*a, "agent", {"kind"});
    if (const json* kind = af.Find("kind")) {
      if (String(*kind, "agent.kind") != "mbrl") {
        ThrowInvalid("agent.kind must be mbrl, got " + Shown(*kind));
      }
    }
  }
  if (const json* n = f.Find("name")) {
    c.name = String(*n, "name");
    if (c.name.size() > 256) ThrowInvalid("name is longer than 256 characters");
  }
  c.state_names = Names(f.Need("state_names"), "state_names");
  c.action_names = Names(f.Need("action_names"), "action_names");
  {
    std::set<std::string> seen;
    const std::vector<std::string> all = c.variable_names();
    for (size_t i = 0; i < all.size(); ++i) {
      if (!seen.insert(all[i]).second) {
        const bool state = i < c.state_names.size();
        const std::string field =
            state ? At("state_names", i) : At("action_names", i - c.state_names.size());
        ThrowInvalid(field + " ('" + all[i] +
                     "') repeats a name; state and action names must be unique");
      }
    }
  }
  c.dt = Number(f.Need("dt"), "dt");
  if (!(c.dt > 0)) ThrowInvalid("dt must be > 0, got " + Shown(f.Need("dt")));
  {
    Fields b(f.Need("action_bounds"), "action_bounds", {"low", "high"});
    c.u_low = Vector(b.Need("low"), "action_bounds.low", c.action_dim(), "action");
    c.u_high = Vector(b.Need("high"), "action_bounds.high", c.action_dim(), "action");
    for (int j = 0; j < c.action_dim(); ++j) {
      if (!(c.u_low(j) < c.u_high(j))) {
        ThrowInvalid(At("action_bounds.low", j) + " must be below " + At("action_bounds.high", j) +
                     " (" + json(c.u_low(j)).dump() + " vs " + json(c.u_high(j)).dump() + ")");
      }
      // Uniform draws scale by the span: it must be a finite number too.
      if (!std::isfinite(c.u_high(j) - c.u_low(j))) {
        ThrowInvalid(At("action_bounds.high", j) + " - " + At("action_bounds.low", j) +
                     " overflows; the span of the bounds must be a finite number");
      }
    }
  }
  if (const json* a = f.Find("angles")) {
    Array(*a, "angles");
    std::vector<int> used;
    for (size_t i = 0; i < a->size(); ++i) {
      const AnglePair p = ParseAnglePair((*a)[i], At("angles", i), c);
      for (int s : {p.cos_index, p.sin_index}) {
        if (std::find(used.begin(), used.end(), s) != used.end()) {
          ThrowInvalid(At("angles", i) + " uses state " + c.state_names[s] +
                       ", which is already in an angle pair");
        }
        used.push_back(s);
      }
      c.angles.push_back(p);
    }
  }
  ParseModel(f.Find("model"), &c);
  if (const json* b = f.Find("buffer")) {
    Fields bf(*b, "buffer", {"capacity"});
    if (const json* x = bf.Find("capacity")) {
      c.buffer_capacity = Integer(*x, "buffer.capacity", 1, kMaxBufferCapacity);
    }
  }
  if (const json* r = f.Find("refit")) {
    Fields rf(*r, "refit", {"every", "window", "min_samples"});
    if (const json* x = rf.Find("every")) c.refit.every = Integer(*x, "refit.every", 0, 1000000000);
    if (const json* x = rf.Find("window")) {
      c.refit.window = Integer(*x, "refit.window", 0, kMaxBufferCapacity);
    }
    if (const json* x = rf.Find("min_samples")) {
      c.refit.min_samples = Integer(*x, "refit.min_samples", 0, kMaxBufferCapacity);
    }
  }
  ParsePlanner(f.Find("planner"), &c);
  if (const json* h = f.Find("history_limit")) {
    c.history_limit = static_cast<int>(Integer(*h, "history_limit", 1, kMaxHistoryLimit));
  }
  c.cost = ParseCost(f.Need("cost"), c);
  const int features = CheckLibrary(c);
  CheckPlanBudget(c, features);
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
  const LibraryOptions& lib = c.model.library;
  json degree = nullptr;
  if (lib.polynomial_degree) {
    degree = *lib.polynomial_degree;
  } else if (lib.terms.empty()) {
    degree = 2;  // the default MakeLibrary applies
  }
  json optimizer;
  if (c.model.kind == "ls") {
    optimizer = {{"alpha", c.model.ridge.alpha}};
  } else {
    const StlsqOptions& s = c.model.stlsq;
    optimizer = {{"threshold", s.threshold},
                 {"alpha", s.alpha},
                 {"max_iter", s.max_iter},
                 {"normalize_columns", s.normalize_columns},
                 {"unbias", s.unbias}};
  }
  out["model"] = {
      {"kind", c.model.kind},
      {"library",
       {{"polynomial_degree", degree}, {"include_bias", lib.include_bias}, {"terms", lib.terms}}},
      {"optimizer", optimizer}};
  out["buffer"] = {{"capacity", c.buffer_capacity}};
  out["refit"] = {
      {"every", c.refit.every}, {"window", c.refit.window}, {"min_samples", c.refit.min_samples}};
  const PlannerOptions& p = c.planner;
  json planner = {{"kind", PlannerKindName(p.kind)},
                  {"horizon", p.horizon},
                  {"population", p.population},
                  {"seed", p.seed}};
  if (p.kind == PlannerOptions::Kind::kCem) {
    planner["iterations"] = p.iterations;
    planner["elites"] = p.elites;
    planner["alpha"] = p.alpha;
    planner["init_std"] = p.init_std;
    planner["min_std"] = p.min_std;
  }
  out["planner"] = planner;
  json terms = json::array();
  for (const CostTerm& t : c.cost.terms()) terms.push_back(CostTermToJson(t, c));
  out["cost"] = {{"terms", terms}};
  out["agent"] = {{"kind", "mbrl"}};
  out["history_limit"] = c.history_limit;
  return out;
}

std::string FormatTimestamp(double seconds) {
  const double whole = std::floor(seconds);
  const time_t tt = static_cast<time_t>(whole);
  int millis = static_cast<int>(std::lround((seconds - whole) * 1000.0));
  time_t shown = tt;
  if (millis >= 1000) {
    millis -= 1000;
    shown += 1;
  }
  std::tm tm{};
  gmtime_r(&shown, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, millis);
  return buf;
}

json SessionToJson(const Session& s) {
  json out = SessionConfigToJson(s.config());
  out["id"] = s.id();
  out["buffer_size"] = s.buffer_size();
  out["model_version"] = s.model_version();
  out["created_at"] = FormatTimestamp(s.created_at());
  return out;
}

json SessionSummaryToJson(const Session& s) {
  return {{"id", s.id()},
          {"name", s.config().name},
          {"kind", s.config().model.kind},
          {"buffer_size", s.buffer_size()},
          {"model_version", s.model_version()},
          {"created_at", FormatTimestamp(s.created_at())}};
}

json ModelSnapshotToJson(const ModelSnapshot& m, const SessionConfig& c) {
  json out;
  out["version"] = m.version;
  out["kind"] = m.model ? m.model->kind() : c.model.kind;
  out["state_names"] = c.state_names;
  out["action_names"] = c.action_names;
  out["features"] = m.features;
  out["equations"] = m.equations;
  json fit = {{"at_transition", m.at_transition}};
  if (m.model) {
    const FitResult& r = m.model->fit();
    out["coefficients"] = MatrixToJson(r.coefficients);
    fit["samples"] = r.samples;
    fit["rmse"] = VectorToJson(r.rmse);
    fit["nonzero"] = r.nonzero;
    fit["seconds"] = FiniteOrNull(r.seconds);
    fit["iterations"] = r.iterations;
  } else {
    out["coefficients"] = json::array();
  }
  out["fit"] = fit;
  return out;
}

TransitionsRequest ParseTransitionsRequest(const json& body, const SessionConfig& c) {
  Fields f(body, "", {"transitions"});
  const json& list = Array(f.Need("transitions"), "transitions");
  if (list.empty()) ThrowInvalid("transitions must hold at least one transition");
  TransitionsRequest out;
  out.batch.reserve(list.size());
  for (size_t i = 0; i < list.size(); ++i)
    ParseOneTransition(list[i], At("transitions", i), c, &out);
  return out;
}

json PushResultToJson(const PushResult& r) {
  return {{"accepted", r.accepted},
          {"buffer_size", r.buffer_size},
          {"model_version", r.model_version},
          {"refit", r.refit}};
}

std::optional<int64_t> ParseRefitRequest(const json& body) {
  Fields f(body, "", {"window"});
  if (const json* w = f.Find("window")) return Integer(*w, "window", 0, kMaxBufferCapacity);
  return std::nullopt;
}

ActRequest ParseActRequest(const json& body, const SessionConfig& c) {
  Fields f(body, "", {"x", "t", "return_plan", "explore", "greedy"});
  ActRequest r;
  r.x = Vector(f.Need("x"), "x", c.state_dim(), "state");
  if (const json* t = f.Find("t")) r.t = Number(*t, "t");
  ParseActOptions(f, &r.options, &r.greedy);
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

StepRequest ParseStepRequest(const json& body, const SessionConfig& c) {
  Fields f(body, "", {"transition", "t", "return_plan", "explore", "greedy"});
  StepRequest r;
  ParseOneTransition(f.Need("transition"), "transition", c, &r.transition);
  if (const json* t = f.Find("t")) {
    r.t = Number(*t, "t");
  } else if (r.transition.has_t[0]) {
    r.t = r.transition.batch[0].t + c.dt;  // the time of x_next
  } else {
    ThrowInvalid("t is required when transition.t is not given");
  }
  ParseActOptions(f, &r.options, &r.greedy);
  return r;
}

json StepResultToJson(const PushResult& push, const ActResult& act) {
  json out = PushResultToJson(push);
  AddActResult(act, &out);
  return out;
}

}  // namespace sindyrl
