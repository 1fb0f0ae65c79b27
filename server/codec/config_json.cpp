#include "codec/config_json.hpp"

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
    for (const auto& item : v.items()) {
      const std::string& key = item.key();  // not a structured binding: clang 14 cannot capture one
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

// Sizes of a network's layers: input, hidden..., output.
std::vector<int> LayerSizes(int input, const std::vector<int>& hidden, int output) {
  std::vector<int> sizes{input};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(output);
  return sizes;
}

// Weights and biases of a dense network with these layer sizes.
int64_t ParameterCount(const std::vector<int>& sizes) {
  int64_t n = 0;
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    n += (static_cast<int64_t>(sizes[l]) + 1) * sizes[l + 1];
  }
  return n;
}

std::string Architecture(const std::vector<int>& sizes) {
  std::string s;
  for (size_t i = 0; i < sizes.size(); ++i) s += (i ? "-" : "") + std::to_string(sizes[i]);
  return s + " relu, linear output";
}

std::vector<int> HiddenSizes(const json& v, const std::string& field) {
  Array(v, field);
  // The core allows at most 8; reading a huge list first would only waste time.
  if (v.size() > 64) ThrowInvalid(field + " must list 1 to 8 hidden layer sizes");
  std::vector<int> out;
  for (size_t i = 0; i < v.size(); ++i) out.push_back(IntegerInt(v[i], At(field, i)));
  return out;
}

WeightInit ParseInit(const json& v, const std::string& field) {
  const std::string name = String(v, field);
  const std::optional<WeightInit> init = ParseWeightInit(name);
  if (!init) {
    ThrowInvalid(field + " must be he_uniform, he_normal, xavier_uniform or lecun_uniform, got " +
                 Shown(v));
  }
  return *init;
}

void ParseNnOptions(const json& v, NnOptions* nn) {
  Fields f(v, "model.nn", {"hidden", "lr", "batch_size", "steps", "first_steps", "init", "seed"});
  if (const json* x = f.Find("hidden")) nn->hidden = HiddenSizes(*x, f.Path("hidden"));
  if (const json* x = f.Find("lr")) nn->lr = Number(*x, f.Path("lr"));
  if (const json* x = f.Find("batch_size")) nn->batch_size = IntegerInt(*x, f.Path("batch_size"));
  if (const json* x = f.Find("steps")) nn->steps = IntegerInt(*x, f.Path("steps"));
  if (const json* x = f.Find("first_steps")) {
    nn->first_steps = IntegerInt(*x, f.Path("first_steps"));
  }
  if (const json* x = f.Find("init")) nn->init = ParseInit(*x, f.Path("init"));
  if (const json* x = f.Find("seed")) nn->seed = Unsigned(*x, f.Path("seed"));
  CheckValid(nn->Validate());
}

void ParseModel(const json* v, SessionConfig* c) {
  ModelOptions& m = c->model;
  if (!v) return;
  Fields f(*v, "model", {"kind", "library", "optimizer", "nn"});
  if (const json* k = f.Find("kind")) {
    const std::string kind = String(*k, "model.kind");
    if (kind != "sindy" && kind != "ls" && kind != "nn") {
      ThrowInvalid("model.kind must be sindy, ls or nn, got " + Shown(*k));
    }
    m.kind = kind;
  }
  if (m.kind == "nn") {
    // A network has no feature library and is trained, not solved for.
    if (f.Has("library")) {
      ThrowInvalid(
          "model.library does not apply to model.kind nn (a network has no feature "
          "library); remove it");
    }
    if (f.Has("optimizer")) {
      ThrowInvalid(
          "model.optimizer does not apply to model.kind nn; its training options are "
          "model.nn (hidden, lr, batch_size, steps, first_steps, init, seed)");
    }
    if (const json* n = f.Find("nn")) ParseNnOptions(*n, &m.nn);
    CheckValid(m.nn.Validate());
    return;
  }
  if (f.Has("nn")) ThrowInvalid("model.nn applies to model.kind nn only, not " + m.kind);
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
  if (!c.model.sparse()) return;
  const int64_t feature_work = population * features;
  if (feature_work > kMaxPlanFeatureWork) {
    ThrowInvalid("planner.population × the library's " + std::to_string(features) +
                 " features is " + std::to_string(feature_work) + "; at most " +
                 std::to_string(kMaxPlanFeatureWork) + " are supported");
  }
}

// Memory and CPU of one network, of the model history and of one fit or plan.
void CheckNnBudget(const SessionConfig& c) {
  const NnOptions& nn = c.model.nn;
  const int64_t params =
      ParameterCount(LayerSizes(c.state_dim() + c.action_dim(), nn.hidden, c.state_dim()));
  const std::string what =
      "model.nn.hidden gives a network of " + std::to_string(params) + " parameters";
  if (params > kMaxNetworkParameters) {
    ThrowInvalid(what + "; at most " + std::to_string(kMaxNetworkParameters) + " are supported");
  }
  if (params * c.history_limit > kMaxHistoryParameters) {
    ThrowInvalid(what + ", and history_limit " + std::to_string(c.history_limit) +
                 " keeps that many copies; at most " + std::to_string(kMaxHistoryParameters) +
                 " parameters in all are supported (lower history_limit)");
  }
  const bool first = nn.first_steps >= nn.steps;
  const int64_t fit = static_cast<int64_t>(first ? nn.first_steps : nn.steps) * nn.batch_size;
  if (fit > kMaxNnFitWork / params) {
    ThrowInvalid(std::string(first ? "model.nn.first_steps" : "model.nn.steps") +
                 " × model.nn.batch_size × the network's " + std::to_string(params) +
                 " parameters is over " + std::to_string(kMaxNnFitWork) +
                 ", the most one fit may cost");
  }
  const int64_t plan = static_cast<int64_t>(c.planner.population) * c.planner.horizon;
  if (plan > kMaxPlanNnWork / params) {
    ThrowInvalid("planner.population × planner.horizon × the network's " + std::to_string(params) +
                 " parameters is over " + std::to_string(kMaxPlanNnWork) +
                 ", the most one plan may cost");
  }
}

// Observation size of a dqn agent: the state, then r(t) and dr/dt per sine reference term.
int DqnObservationSize(const SessionConfig& c) {
  int n = c.state_dim();
  if (c.agent.dqn.observation == DqnObservation::kStateReference) {
    for (const CostTerm& t : c.cost.terms()) {
      if (t.kind == CostTerm::Kind::kStateReference) n += 2;
    }
  }
  return n;
}

std::vector<int> DqnLayers(const SessionConfig& c) {
  return LayerSizes(DqnObservationSize(c), c.agent.dqn.hidden, c.agent.dqn.actions);
}

// What DqnAgent's constructor would refuse, said in terms of the request, and the budget.
void CheckDqn(const SessionConfig& c) {
  const DqnOptions& d = c.agent.dqn;
  if (c.action_dim() != 1) {
    ThrowInvalid("agent.kind dqn supports exactly one action; action_names has " +
                 std::to_string(c.action_dim()));
  }
  if (d.observation == DqnObservation::kStateReference && DqnObservationSize(c) == c.state_dim()) {
    ThrowInvalid(
        "agent.observation state+reference needs a cost term with a sine reference; cost.terms "
        "has none");
  }
  const int64_t params = ParameterCount(DqnLayers(c));
  if (params > kMaxNetworkParameters) {
    ThrowInvalid("agent.hidden gives a Q-network of " + std::to_string(params) +
                 " parameters; at most " + std::to_string(kMaxNetworkParameters) +
                 " are supported");
  }
  if (params * d.batch_size > kMaxDqnStepWork) {
    ThrowInvalid("agent.batch_size × the Q-network's " + std::to_string(params) +
                 " parameters is " + std::to_string(params * d.batch_size) + "; at most " +
                 std::to_string(kMaxDqnStepWork) + " (one gradient step per transition)");
  }
  const int64_t replay = d.buffer_capacity * DqnObservationSize(c);
  if (replay > kMaxDqnReplayValues) {
    ThrowInvalid("agent.buffer_capacity × the observation's " +
                 std::to_string(DqnObservationSize(c)) + " values is " + std::to_string(replay) +
                 "; at most " + std::to_string(kMaxDqnReplayValues) + " are supported");
  }
}

// The agent's own fields; `kind` decides which are allowed.
void ParseAgent(const json& v, SessionConfig* c) {
  if (!v.is_object()) ThrowInvalid("agent must be an object, not " + std::string(TypeName(v)));
  std::string kind = "mbrl";
  if (const auto k = v.find("kind"); k != v.end() && !k->is_null()) {
    kind = String(*k, "agent.kind");
    if (kind != "mbrl" && kind != "dqn") {
      ThrowInvalid("agent.kind must be mbrl or dqn, got " + Shown(*k));
    }
  }
  if (kind == "mbrl") {
    Fields(v, "agent", {"kind"}, " for agent.kind mbrl (only dqn takes options)");
    return;
  }
  c->agent.kind = kind;
  Fields f(v, "agent",
           {"kind", "hidden", "actions", "epsilon_start", "epsilon_decay", "epsilon_min",
            "buffer_capacity", "gamma", "lr", "batch_size", "target_sync", "loss", "observation",
            "init", "seed"});
  DqnOptions& d = c->agent.dqn;
  if (const json* x = f.Find("hidden")) d.hidden = HiddenSizes(*x, f.Path("hidden"));
  if (const json* x = f.Find("actions")) d.actions = IntegerInt(*x, f.Path("actions"));
  if (const json* x = f.Find("epsilon_start")) {
    d.epsilon_start = Number(*x, f.Path("epsilon_start"));
  }
  if (const json* x = f.Find("epsilon_decay")) {
    d.epsilon_decay = Number(*x, f.Path("epsilon_decay"));
  }
  if (const json* x = f.Find("epsilon_min")) d.epsilon_min = Number(*x, f.Path("epsilon_min"));
  if (const json* x = f.Find("buffer_capacity")) {
    d.buffer_capacity = Integer(*x, f.Path("buffer_capacity"), 1, 1000000);
  }
  if (const json* x = f.Find("gamma")) d.gamma = Number(*x, f.Path("gamma"));
  if (const json* x = f.Find("lr")) d.lr = Number(*x, f.Path("lr"));
  if (const json* x = f.Find("batch_size")) d.batch_size = IntegerInt(*x, f.Path("batch_size"));
  if (const json* x = f.Find("target_sync")) {
    d.target_sync = IntegerInt(*x, f.Path("target_sync"));
  }
  if (const json* x = f.Find("loss")) {
    const std::optional<DqnLoss> loss = ParseDqnLoss(String(*x, f.Path("loss")));
    if (!loss) ThrowInvalid("agent.loss must be huber or squared, got " + Shown(*x));
    d.loss = *loss;
  }
  if (const json* x = f.Find("observation")) {
    const std::optional<DqnObservation> o = ParseDqnObservation(String(*x, f.Path("observation")));
    if (!o) ThrowInvalid("agent.observation must be state or state+reference, got " + Shown(*x));
    d.observation = *o;
  }
  if (const json* x = f.Find("init")) d.init = ParseInit(*x, f.Path("init"));
  if (const json* x = f.Find("seed")) d.seed = Unsigned(*x, f.Path("seed"));
  CheckValid(d.Validate());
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

void ParseActOptions(const Fields& f, const SessionConfig& c, ActOptions* options) {
  if (const json* x = f.Find("return_plan")) options->return_plan = Bool(*x, f.Path("return_plan"));
  if (const json* x = f.Find("explore")) options->explore = Bool(*x, f.Path("explore"));
  if (const json* x = f.Find("greedy")) options->greedy = Bool(*x, f.Path("greedy"));
  if (options->explore && c.agent.dqn_agent()) {
    ThrowInvalid(f.Path("explore") +
                 " applies to agent.kind mbrl only; a dqn agent explores ε-greedily on its own "
                 "(greedy: true asks for its policy's action)");
  }
}

void AddActResult(const ActResult& r, json* out) {
  (*out)["u"] = VectorToJson(r.u);
  (*out)["source"] = r.source;
  (*out)["model_version"] = r.model_version;
  (*out)["expected_cost"] = r.expected_cost ? FiniteOrNull(*r.expected_cost) : json(nullptr);
  if (r.plan.rows() > 0) (*out)["plan"] = MatrixToJson(r.plan);
}

json ModelOptionsToJson(const ModelOptions& m) {
  if (m.kind == "nn") {
    const NnOptions& nn = m.nn;
    return {{"kind", "nn"},
            {"nn",
             {{"hidden", nn.hidden},
              {"lr", nn.lr},
              {"batch_size", nn.batch_size},
              {"steps", nn.steps},
              {"first_steps", nn.first_steps},
              {"init", WeightInitName(nn.init)},
              {"seed", nn.seed}}}};
  }
  const LibraryOptions& lib = m.library;
  json degree = nullptr;
  if (lib.polynomial_degree) {
    degree = *lib.polynomial_degree;
  } else if (lib.terms.empty()) {
    degree = 2;  // the default MakeLibrary applies
  }
  json optimizer;
  if (m.kind == "ls") {
    optimizer = {{"alpha", m.ridge.alpha}};
  } else {
    const StlsqOptions& s = m.stlsq;
    optimizer = {{"threshold", s.threshold},
                 {"alpha", s.alpha},
                 {"max_iter", s.max_iter},
                 {"normalize_columns", s.normalize_columns},
                 {"unbias", s.unbias}};
  }
  return {
      {"kind", m.kind},
      {"library",
       {{"polynomial_degree", degree}, {"include_bias", lib.include_bias}, {"terms", lib.terms}}},
      {"optimizer", optimizer}};
}

json AgentOptionsToJson(const AgentOptions& a) {
  if (!a.dqn_agent()) return {{"kind", "mbrl"}};
  const DqnOptions& d = a.dqn;
  return {{"kind", "dqn"},
          {"hidden", d.hidden},
          {"actions", d.actions},
          {"epsilon_start", d.epsilon_start},
          {"epsilon_decay", d.epsilon_decay},
          {"epsilon_min", d.epsilon_min},
          {"buffer_capacity", d.buffer_capacity},
          {"gamma", d.gamma},
          {"lr", d.lr},
          {"batch_size", d.batch_size},
          {"target_sync", d.target_sync},
          {"loss", DqnLossName(d.loss)},
          {"observation", DqnObservationName(d.observation)},
          {"init", WeightInitName(d.init)},
          {"seed", d.seed}};
}

// The fields every model report has; a network has no library, Ξ or equations.
json ModelHeader(const std::string& kind, const SessionConfig& c) {
  return {{"kind", kind}, {"state_names", c.state_names}, {"action_names", c.action_names}};
}

void NoCoefficients(const std::string& why, json* out) {
  (*out)["features"] = nullptr;
  (*out)["coefficients"] = nullptr;
  (*out)["equations"] = nullptr;
  (*out)["note"] = why;
}

}  // namespace

json FiniteOrNull(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

SessionConfig ParseSessionConfig(const json& body) {
  Fields f(body, "",
           {"name", "state_names", "action_names", "dt", "action_bounds", "angles", "model",
            "buffer", "refit", "planner", "cost", "agent", "history_limit"});
  SessionConfig c;
  // The agent decides which other fields are used, so it is read first.
  if (const json* a = f.Find("agent")) ParseAgent(*a, &c);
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
  // A dqn session does not use model, refit or planner, but keeps and echoes them as given,
  // so they are checked the same way.
  if (c.model.sparse()) {
    CheckPlanBudget(c, CheckLibrary(c));
  } else {
    CheckPlanBudget(c, 0);
    CheckNnBudget(c);
  }
  if (c.agent.dqn_agent()) CheckDqn(c);
  return c;
}

SessionConfig ParseSessionConfig(const json& body, const SessionLimits& limits) {
  SessionConfig c = ParseSessionConfig(body);
  CheckSessionLimits(c, limits);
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
  out["model"] = ModelOptionsToJson(c.model);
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
  out["agent"] = AgentOptionsToJson(c.agent);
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
          {"agent", s.config().agent.kind},
          {"buffer_size", s.buffer_size()},
          {"model_version", s.model_version()},
          {"created_at", FormatTimestamp(s.created_at())}};
}

json ModelSnapshotToJson(const ModelSnapshot& m, const SessionConfig& c) {
  json out = ModelHeader(m.model ? m.model->kind() : m.kind, c);
  out["version"] = m.version;
  json fit = {{"at_transition", m.at_transition}};
  if (m.model) {
    out["features"] = m.features;
    out["coefficients"] = MatrixToJson(m.model->fit().coefficients);
    out["equations"] = m.equations;
    const FitResult& r = m.model->fit();
    fit["samples"] = r.samples;
    fit["rmse"] = VectorToJson(r.rmse);
    fit["nonzero"] = r.nonzero;
    fit["seconds"] = FiniteOrNull(r.seconds);
    fit["iterations"] = r.iterations;
  } else if (m.nn) {
    NoCoefficients(
        "model.kind nn is a neural network: it has no feature library, coefficients (Ξ) or "
        "equations; network and fit describe it",
        &out);
    const NnFitReport& r = m.nn->report();
    out["network"] = {{"architecture", r.architecture},
                      {"layers", r.layers},
                      {"parameters", r.parameters},
                      {"init", WeightInitName(c.model.nn.init)}};
    fit["samples"] = r.samples;
    fit["rmse"] = VectorToJson(r.rmse);
    fit["seconds"] = FiniteOrNull(r.seconds);
    fit["steps"] = r.steps;
    fit["total_steps"] = r.total_steps;
    fit["fit_index"] = r.fit_index;
    fit["initial_loss"] = FiniteOrNull(r.initial_loss);
    fit["loss"] = FiniteOrNull(r.loss);
  }
  out["fit"] = fit;
  return out;
}

json DqnReportToJson(const SessionConfig& c, const DqnStats& stats) {
  json out = ModelHeader("dqn", c);
  NoCoefficients(
      "agent.kind dqn learns no dynamics model: it has no Ξ, refit and predict are refused, and "
      "agent describes its Q-network",
      &out);
  const DqnOptions& d = c.agent.dqn;
  const std::vector<int> layers = DqnLayers(c);
  const Eigen::VectorXd grid = Eigen::VectorXd::LinSpaced(d.actions, c.u_low(0), c.u_high(0));
  out["agent"] = {{"kind", "dqn"},
                  {"architecture", Architecture(layers)},
                  {"layers", layers},
                  {"parameters", ParameterCount(layers)},
                  {"observation", DqnObservationName(d.observation)},
                  {"action_grid", VectorToJson(grid)},
                  {"epsilon", FiniteOrNull(stats.epsilon)},
                  {"transitions", stats.transitions},
                  {"buffer_size", stats.buffer_size},
                  {"gradient_steps", stats.gradient_steps},
                  {"target_syncs", stats.target_syncs},
                  {"loss_function", DqnLossName(d.loss)},
                  {"loss", stats.loss ? FiniteOrNull(*stats.loss) : json(nullptr)}};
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

}  // namespace sindyrl
