#include "harness.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "api/api.hpp"
#include "app/router.hpp"
#include "codec/fast_transitions.hpp"
#include "codec/json_body.hpp"
#include "codec/request_codec.hpp"
#include "core/error.hpp"
#include "http/request_parser.hpp"
#include "learner/dqn_learner.hpp"
#include "limits/budget.hpp"
#include "metrics/metrics.hpp"
#include "planner/planner.hpp"
#include "registry/session_registry.hpp"

namespace sindyrl_fuzz {
namespace {

using nlohmann::json;
using sindyrl::Api;
using sindyrl::ApiResponse;
using sindyrl::Error;
using sindyrl::ErrorCode;
using sindyrl::InvalidJson;
using sindyrl::Session;
using sindyrl::SessionConfig;

constexpr const char* kOtherTenant = "other";

// ---------------------------------------------------------------------------------------------
// Fixtures: one session of every kind, small enough that a plan or a refit takes microseconds.

enum class Data { kPendulum, kOscillator, kPlanar };

struct Fixture {
  const char* tenant;
  const char* config;
  Data data;
  int transitions;  // pushed in batches of 20 (automatic refits happen as configured)
  bool refit;       // then one explicit refit
};

const std::array<Fixture, 7> kFixtures = {{
    // 0: the contract's pendulum (sindy, automatic refits), fitted.
    {sindyrl::kAnonymousTenant, R"json({"name": "pendulum",
      "state_names": ["cos_th", "sin_th", "thdot"], "action_names": ["u"], "dt": 0.05,
      "action_bounds": {"low": [-4], "high": [4]}, "angles": [{"cos": "cos_th", "sin": "sin_th"}],
      "model": {"kind": "sindy", "library": {"polynomial_degree": 2},
                "optimizer": {"threshold": 0.05, "alpha": 1e-4}},
      "buffer": {"capacity": 1000}, "refit": {"every": 25, "window": 200, "min_samples": 25},
      "planner": {"kind": "random_shooting", "horizon": 12, "population": 48, "seed": 1},
      "cost": {"terms": [
        {"angle": {"cos": "cos_th", "sin": "sin_th"}, "target": 3.141592653589793, "weight": 1},
        {"state": "thdot", "weight": 0.1}, {"action": "u", "weight": 0.001}]}})json",
     Data::kPendulum, 50, false},
    // 1: the same pendulum with cem and manual refits, too few transitions to fit.
    {sindyrl::kAnonymousTenant, R"json({"name": "pendulum-unfitted",
      "state_names": ["cos_th", "sin_th", "thdot"], "action_names": ["u"], "dt": 0.05,
      "action_bounds": {"low": [-4], "high": [4]}, "angles": [{"cos": "cos_th", "sin": "sin_th"}],
      "refit": {"every": 0},
      "planner": {"kind": "cem", "horizon": 8, "population": 16, "iterations": 2, "seed": 4},
      "cost": {"terms": [{"angle": {"cos": "cos_th", "sin": "sin_th"}, "target": 3.14159}]}})json",
     Data::kPendulum, 5, false},
    // 2: an oscillator, ls on a cubic library, cem, a sine reference; fitted by hand.
    {sindyrl::kAnonymousTenant, R"json({"name": "oscillator-ls",
      "state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
      "action_bounds": {"low": [-1], "high": [1]},
      "model": {"kind": "ls", "library": {"polynomial_degree": 3}, "optimizer": {"alpha": 1e-6}},
      "refit": {"every": 0, "window": 0, "min_samples": 0},
      "planner": {"kind": "cem", "horizon": 10, "population": 32, "iterations": 3, "elites": 4,
                  "alpha": 0.2, "init_std": 0.4, "min_std": 0.01, "seed": 7},
      "cost": {"terms": [
        {"state": "p", "reference": {"sine": {"amplitude": 0.5, "period": 4}}, "weight": 1},
        {"action": "u", "weight": 0.01}]}, "history_limit": 3})json",
     Data::kOscillator, 80, true},
    // 3: the oscillator with a small network, automatic refits.
    {sindyrl::kAnonymousTenant, R"json({"name": "oscillator-nn",
      "state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
      "action_bounds": {"low": [-1], "high": [1]},
      "model": {"kind": "nn", "nn": {"hidden": [8], "batch_size": 16, "steps": 10,
                                     "first_steps": 30, "seed": 3}},
      "refit": {"every": 20, "window": 100, "min_samples": 20},
      "planner": {"horizon": 8, "population": 16, "seed": 2},
      "cost": {"terms": [{"state": "p", "target": 0.5}]}, "history_limit": 4})json",
     Data::kOscillator, 40, false},
    // 4: a dqn agent on the pendulum observing a sine reference.
    {sindyrl::kAnonymousTenant, R"json({"name": "pendulum-dqn",
      "state_names": ["cos_th", "sin_th", "thdot"], "action_names": ["u"], "dt": 0.05,
      "action_bounds": {"low": [-2], "high": [2]}, "angles": [{"cos": "cos_th", "sin": "sin_th"}],
      "agent": {"kind": "dqn", "hidden": [8], "actions": 5, "batch_size": 8,
                "buffer_capacity": 64, "target_sync": 10, "observation": "state+reference",
                "loss": "squared", "init": "xavier_uniform", "seed": 5},
      "cost": {"terms": [
        {"state": "thdot", "reference": {"sine": {"amplitude": 1, "period": 2}}, "weight": 0.1},
        {"angle": {"cos": "cos_th", "sin": "sin_th"}, "target": 3.14159}]}})json",
     Data::kPendulum, 30, false},
    // 5: two actions, explicit terms, normalised columns, a 40-transition ring that wraps.
    {sindyrl::kAnonymousTenant, R"json({"name": "planar",
      "state_names": ["x", "y"], "action_names": ["a", "b"], "dt": 0.02,
      "action_bounds": {"low": [-1, -2], "high": [1, 0.5]},
      "model": {"kind": "sindy",
                "library": {"polynomial_degree": 1, "include_bias": false,
                            "terms": ["1", "sin(x)", "cos(y) * a", "x^3", "x*y*b"]},
                "optimizer": {"threshold": 0.01, "alpha": 0.05, "max_iter": 5,
                              "normalize_columns": true, "unbias": false}},
      "buffer": {"capacity": 40}, "refit": {"every": 5, "window": 0, "min_samples": 10},
      "planner": {"horizon": 5, "population": 8, "seed": 9},
      "cost": {"terms": [{"state": "x", "target": 1}, {"state": "y"}, {"action": "a"},
                         {"action": "b", "weight": 0.5}]}, "history_limit": 2})json",
     Data::kPlanar, 60, false},
    // 6: another tenant's session: every other tenant must see "no such session".
    {kOtherTenant, R"json({"name": "other-tenant",
      "state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
      "action_bounds": {"low": [-1], "high": [1]},
      "model": {"kind": "sindy", "library": {"polynomial_degree": 1}},
      "refit": {"every": 0, "window": 0, "min_samples": 0},
      "planner": {"horizon": 6, "population": 12, "seed": 3},
      "cost": {"terms": [{"state": "p", "target": 0.5}]}})json",
     Data::kOscillator, 30, true},
}};

// A 64-bit LCG: the same transitions on every standard library.
class Lcg {
 public:
  explicit Lcg(uint64_t seed) : s_(seed * 6364136223846793005ULL + 1442695040888963407ULL) {}
  double Uniform(double lo, double hi) {
    s_ = s_ * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * (static_cast<double>(s_ >> 11) * 0x1.0p-53);
  }

 private:
  uint64_t s_;
};

json MakeTransitions(Data data, int first, int n, double dt) {
  Lcg rng(static_cast<uint64_t>(first) + 17);
  json list = json::array();
  for (int i = first; i < first + n; ++i) {
    const double t = i * dt;
    switch (data) {
      case Data::kPendulum: {
        const double th = rng.Uniform(-3.1, 3.1), w = rng.Uniform(-2, 2), u = rng.Uniform(-2, 2);
        const double th2 = th + dt * w, w2 = w + dt * (-0.1 * w - 9.81 * std::sin(th) + u);
        list.push_back({{"x", {std::cos(th), std::sin(th), w}},
                        {"u", {u}},
                        {"x_next", {std::cos(th2), std::sin(th2), w2}},
                        {"t", t}});
        break;
      }
      case Data::kOscillator: {
        const double p = rng.Uniform(-1, 1), v = rng.Uniform(-1, 1), u = rng.Uniform(-1, 1);
        list.push_back(
            {{"x", {p, v}}, {"u", {u}}, {"x_next", {p + dt * v, v + dt * (u - p)}}, {"t", t}});
        break;
      }
      case Data::kPlanar: {
        const double x = rng.Uniform(-1, 1), y = rng.Uniform(-1, 1);
        const double a = rng.Uniform(-1, 1), b = rng.Uniform(-2, 0.5);
        list.push_back({{"x", {x, y}},
                        {"u", {a, b}},
                        {"x_next", {x + dt * (y + a), y + dt * (b - std::sin(x))}},
                        {"t", t}});
        break;
      }
    }
  }
  return {{"transitions", list}};
}

// ---------------------------------------------------------------------------------------------
// Findings.

[[noreturn]] void Finding(const std::string& request, const std::string& what) {
  std::fprintf(stderr, "\n==== sindyrl fuzz finding ====\nrequest: %s\n%s\n", request.c_str(),
               what.c_str());
  std::fflush(stderr);
  std::abort();
}

// What a failed request must leave as it was.
struct SessionState {
  int64_t buffer_size = 0;
  int64_t model_version = 0;
  size_t history = 0;
  int64_t agent_transitions = 0;
  bool operator==(const SessionState&) const = default;
  std::string Describe() const {
    return "buffer_size " + std::to_string(buffer_size) + ", model_version " +
           std::to_string(model_version) + ", history " + std::to_string(history) +
           ", agent transitions " + std::to_string(agent_transitions);
  }
};

SessionState StateOf(const Session& s) {
  SessionState st;
  st.buffer_size = s.buffer_size();
  st.model_version = s.model_version();
  st.history = s.history().size();
  if (const auto* dqn = dynamic_cast<const sindyrl::DqnLearner*>(&s.learner())) {
    st.agent_transitions = dqn->stats().transitions;
  }
  return st;
}

// ---------------------------------------------------------------------------------------------
// Work bounds for sessions an input creates: the daemon accepts plans and fits of seconds
// (limits/budget.hpp), which would make the fuzzer crawl. On a session over these bounds the
// POST routes run their parsers only.

bool Cheap(const Session& s) {
  const SessionConfig& c = s.config();
  // budget.cpp's count of an act's rollout row-steps (for ilqr its line search and Jacobians).
  const double plan = static_cast<double>(sindyrl::PlanBudget(c));
  if (c.agent.kind == sindyrl::AgentKind::kDqn) {
    return double(sindyrl::ParameterCount(c.dqn_layers())) * c.agent.dqn.batch_size <= 5e4;
  }
  if (sindyrl::IsSparse(c.model.kind)) {
    const double p = c.library_features();
    return p <= 60 && plan * (p + c.state_dim()) <= 4e5;
  }
  const double params = double(sindyrl::ParameterCount(c.nn_layers()));
  const double steps = std::max(c.model.nn.steps, c.model.nn.first_steps);
  return params * steps * c.model.nn.batch_size <= 3e6 && plan * params <= 3e6;
}

json Body(const std::string& text, bool empty_is_object = false) {
  return sindyrl::ParseJsonBody(text, empty_is_object);
}

// The parser alone of a POST route on a session over the work bounds.
void ParseOnly(const std::string& path, const std::string& body, const SessionConfig& config) {
  const auto ends = [&path](const char* s) {
    const std::string suffix = s;
    return path.size() >= suffix.size() &&
           path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  if (ends("/transitions")) {
    sindyrl::ParseTransitionsRequest(Body(body), config);
  } else if (ends("/refit")) {
    sindyrl::ParseRefitRequest(Body(body, true));
  } else if (ends("/act")) {
    sindyrl::ParseActRequest(Body(body), config);
  } else if (ends("/predict")) {
    sindyrl::ParsePredictRequest(Body(body), config);
  } else if (ends("/step")) {
    sindyrl::ParseStepRequest(Body(body), config);
  } else if (ends("/linearize")) {
    sindyrl::ParseLinearizeRequest(Body(body), config);
  } else if (ends("/lqr")) {
    sindyrl::ParseLqrRequest(Body(body), config);
  }
}

// ---------------------------------------------------------------------------------------------
// The harness state: one registry for the process, fixtures rebuilt when touched.

class Harness {
 public:
  Harness()
      : registry_(Options()),
        api_(&registry_, &metrics_, sindyrl::SessionLimits{}),
        router_(&api_, &metrics_, &registry_) {
    // One rollout thread: the same answers, and coverage that does not depend on timing.
    sindyrl::SetRolloutThreads(1);
    ids_.resize(kFixtures.size());
    dirty_.assign(kFixtures.size(), true);
  }

  void Run(const std::string& input) {
    Rebuild();
    created_.clear();
    std::string last_created;
    size_t pos = 0;
    for (int n = 0; n < kMaxRequests && pos <= input.size(); ++n) {
      size_t end = input.find("\n%%\n", pos);
      const size_t next = end == std::string::npos ? input.size() + 1 : end + 4;
      if (end == std::string::npos) end = input.size();
      RunRequest(input.substr(pos, end - pos), &last_created);
      pos = next;
    }
    // Sessions this input created go; fixtures it touched are rebuilt before the next.
    for (const auto& [tenant, id] : created_) registry_.Remove(id, tenant);
  }

 private:
  static sindyrl::RegistryOptions Options() {
    sindyrl::RegistryOptions o;
    o.node_id = "fuzz";
    o.max_sessions = kFixtures.size() + 6;  // an input can reach both limits
    o.max_sessions_per_tenant = kFixtures.size() + 3;
    return o;
  }

  void Rebuild() {
    for (size_t i = 0; i < kFixtures.size(); ++i) {
      if (!dirty_[i]) continue;
      const Fixture& f = kFixtures[i];
      if (!ids_[i].empty()) registry_.Remove(ids_[i], f.tenant);
      try {
        const ApiResponse r = api_.CreateSession(f.tenant, Body(f.config));
        ids_[i] = r.body["id"].get<std::string>();
        const double dt = r.body["dt"].get<double>();
        for (int first = 0; first < f.transitions; first += 20) {
          const int n = std::min(20, f.transitions - first);
          api_.AddTransitions(f.tenant, ids_[i], MakeTransitions(f.data, first, n, dt));
        }
        if (f.refit) api_.Refit(f.tenant, ids_[i], json::object());
      } catch (const std::exception& e) {
        Finding("(building fixture " + std::to_string(i) + ")", e.what());
      }
      dirty_[i] = false;
    }
  }

  // "{N}" → fixture N's id, "{new}" → the session created last in this input.
  std::string Substitute(std::string path, const std::string& last_created) const {
    for (size_t at = path.find('{'); at != std::string::npos; at = path.find('{', at + 1)) {
      const size_t close = path.find('}', at);
      if (close == std::string::npos) break;
      const std::string key = path.substr(at + 1, close - at - 1);
      std::string id;
      if (key == "new") {
        id = last_created.empty() ? "none" : last_created;
      } else if (key.size() == 1 && key[0] >= '0' && key[0] <= '9') {
        id = ids_[static_cast<size_t>(key[0] - '0') % ids_.size()];
      } else {
        continue;
      }
      path.replace(at, close - at + 1, id);
      at += id.empty() ? 0 : id.size() - 1;
    }
    return path;
  }

  int FixtureOf(const std::string& id) const {
    for (size_t i = 0; i < ids_.size(); ++i) {
      if (ids_[i] == id) return static_cast<int>(i);
    }
    return -1;
  }

  // The request as the daemon's parser frames it: a request line, Host, Content-Length and
  // the body. nullopt when the parser refuses it (the daemon answers 400 before routing).
  static std::optional<sindyrl::HttpRequest> Frame(const std::string& method,
                                                   const std::string& target,
                                                   const std::string& body) {
    const std::string text = method + " " + target + " HTTP/1.1\r\nHost: fuzz\r\nContent-Length: " +
                             std::to_string(body.size()) + "\r\n\r\n" + body;
    sindyrl::RequestParser parser;
    size_t used = 0;
    if (parser.Feed(text, &used) != sindyrl::RequestParser::Status::kHeadComplete) {
      return std::nullopt;
    }
    parser.ReadBody();
    size_t rest = 0;
    if (parser.Feed(std::string_view(text).substr(used), &rest) !=
        sindyrl::RequestParser::Status::kMessageComplete) {
      Finding(method + " " + target, "a framed body did not complete the message");
    }
    return parser.request();
  }

  void RunRequest(const std::string& text, std::string* last_created) {
    const size_t eol = text.find('\n');
    const std::string line = text.substr(0, eol);
    const std::string body = eol == std::string::npos ? std::string() : text.substr(eol + 1);
    std::string tenant = sindyrl::kAnonymousTenant;
    // "METHOD PATH [as=TENANT]".
    const size_t sp = line.find(' ');
    if (sp == std::string::npos || sp == 0) return;
    const std::string method = line.substr(0, sp);
    std::string path = line.substr(sp + 1);
    if (const size_t as = path.find(" as="); as != std::string::npos) {
      tenant = path.substr(as + 4);
      path.resize(as);
    }
    path = Substitute(path, *last_created);
    std::optional<sindyrl::HttpRequest> framed = Frame(method, path, body);
    if (!framed) return;  // 400 bad_request from the transport: no route runs
    sindyrl::HttpRequest& req = *framed;
    req.tenant = tenant;
    router_.Match(req);
    const std::string shown = method + " " + path + " (tenant " + tenant + ")";

    // The session this request addresses, if it exists for this tenant.
    const std::string id = router_.SessionId(req);
    std::shared_ptr<Session> session;
    if (!id.empty()) session = registry_.Find(id, tenant);
    const bool writes = router_.Serves(req.route, method) && method != "GET" && method != "HEAD" &&
                        method != "OPTIONS";
    if (session && writes) {
      const int fixture = FixtureOf(id);
      if (fixture >= 0) dirty_[static_cast<size_t>(fixture)] = true;
      if (fixture < 0 && method == "POST" && !Cheap(*session)) {
        Catch(shown, [&] { ParseOnly(req.path, req.body, session->config()); });
        return;
      }
    }
    if (session && method == "POST" && req.path.size() > 12 &&
        req.path.compare(req.path.size() - 12, 12, "/transitions") == 0) {
      CheckFastTransitions(shown, req.body, session->config());
    }
    const std::optional<SessionState> before =
        session ? std::optional<SessionState>(StateOf(*session)) : std::nullopt;
    const sindyrl::HttpResponse r = router_.Handle(req);
    if (r.status >= 500 || r.status < 200) {
      Finding(shown, "status " + std::to_string(r.status) + ": " + r.body.substr(0, 2000));
    }
    if (r.status == 201) {
      const json created = json::parse(r.body, nullptr, false);
      if (created.is_object() && created.contains("id") && created["id"].is_string()) {
        *last_created = created["id"].get<std::string>();
        created_.emplace_back(tenant, *last_created);
      }
    }
    if (r.status >= 400 && before) {
      const SessionState after = StateOf(*session);
      if (!(after == *before)) {
        Finding(shown, "a failed request changed its session: before " + before->Describe() +
                           ", after " + after.Describe() + "\nbody: " + body.substr(0, 2000));
      }
    }
  }

  // The hot transitions parser accepts only what the general one accepts, with the same bits.
  void CheckFastTransitions(const std::string& shown, const std::string& body,
                            const SessionConfig& config) {
    const std::optional<sindyrl::TransitionsRequest> fast =
        sindyrl::FastParseTransitions(body, config);
    if (!fast) return;
    std::optional<sindyrl::TransitionsRequest> general;
    try {
      general = sindyrl::ParseTransitionsRequest(Body(body), config);
    } catch (const std::exception& e) {
      Finding(shown, std::string("the fast transitions parser accepted what the general one "
                                 "refuses (") +
                         e.what() + ")\nbody: " + body.substr(0, 2000));
      return;
    }
    const auto same = [](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
      return a.size() == b.size() &&
             std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
    };
    bool equal = fast->batch.size() == general->batch.size() && fast->has_t == general->has_t;
    for (size_t i = 0; equal && i < fast->batch.size(); ++i) {
      const sindyrl::Transition& a = fast->batch[i];
      const sindyrl::Transition& b = general->batch[i];
      equal = same(a.x, b.x) && same(a.u, b.u) && same(a.x_next, b.x_next) &&
              std::memcmp(&a.t, &b.t, sizeof(double)) == 0;
    }
    if (!equal) {
      Finding(shown,
              "the fast and the general transitions parsers differ\nbody: " + body.substr(0, 2000));
    }
  }

  // Runs a parser alone as the router would; true when it failed with a 4xx. What the router
  // would answer 500 (Error kInternal, bad_alloc, any other exception) is a finding.
  template <typename F>
  bool Catch(const std::string& shown, F&& f) {
    try {
      f();
      return false;
    } catch (const InvalidJson&) {
      return true;
    } catch (const Error& e) {
      if (e.code() == ErrorCode::kInternal) Finding(shown, std::string("internal: ") + e.what());
      return true;
    } catch (const std::bad_alloc&) {
      Finding(shown, "std::bad_alloc");
    } catch (const std::exception& e) {
      Finding(shown, std::string("exception: ") + e.what());
    }
  }

  sindyrl::Metrics metrics_;
  sindyrl::SessionRegistry registry_;
  Api api_;
  sindyrl::Router router_;
  std::vector<std::string> ids_;
  std::vector<bool> dirty_;
  std::vector<std::pair<std::string, std::string>> created_;  // (tenant, id)
};

}  // namespace

void RunOne(const uint8_t* data, size_t size) {
  static Harness* harness = new Harness();  // never destroyed: libFuzzer exits from anywhere
  harness->Run(std::string(reinterpret_cast<const char*>(data), size));
}

}  // namespace sindyrl_fuzz
