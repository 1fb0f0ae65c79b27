#pragma once
// The requests the crash-point test sends (tests/integration/test_crash_points.cpp): the child
// (tests/server/crash_child/crash_child.cpp) runs them through the daemon's router and store,
// killed at one file operation; the test then checks a restarted sindyrld against what the
// child acknowledged. Shared so both see the same steps. Every journal boundary occurs:
// session creation, record appends (transitions and models), snapshots, deletion.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace sindyrl_test {

struct CrashStep {
  std::string method;   // "POST", "DELETE"
  std::string session;  // the session's name ("a", "b", "c"): its id once created
  std::string route;    // "" (create), "/transitions", "/refit", "/step", "delete"
  nlohmann::json body;
  int status;  // the answer when all goes well
};

// A small sindy session whose log passes a full buffer (30 rows × 6 doubles: 1440 bytes)
// within a few requests, so that with --snapshot-bytes 1 the workload compacts.
inline nlohmann::json CrashConfig(const std::string& name) {
  nlohmann::json config = nlohmann::json::parse(R"({
    "state_names": ["p", "v"], "action_names": ["u"], "dt": 0.125,
    "action_bounds": {"low": [-1], "high": [1]},
    "buffer": {"capacity": 30}, "history_limit": 3,
    "model": {"kind": "sindy", "library": {"polynomial_degree": 1},
              "optimizer": {"threshold": 0.01, "alpha": 1e-6}},
    "refit": {"every": 10, "window": 30, "min_samples": 10},
    "planner": {"kind": "random_shooting", "horizon": 4, "population": 16, "seed": 3},
    "cost": {"terms": [{"state": "p", "target": 0.5}]}
  })");
  config["name"] = name;
  return config;
}

// n transitions of p' = v, v' = u by exact Euler steps, on a grid of multiples of 1/64 so that
// every number survives JSON both ways exactly; `seed` moves the grid.
inline nlohmann::json CrashTransitions(int n, int seed) {
  nlohmann::json list = nlohmann::json::array();
  for (int i = 0; i < n; ++i) {
    const int k = seed * 37 + i * 11;
    const double p = ((k * 7) % 64 - 32) / 64.0, v = ((k * 13) % 64 - 32) / 64.0;
    const double u = ((k * 5) % 32 - 16) / 32.0;
    list.push_back({{"x", {p, v}},
                    {"u", {u}},
                    {"x_next", {p + 0.125 * v, v + 0.125 * u}},
                    {"t", 0.125 * (seed * 100 + i)}});
  }
  return list;
}

inline std::vector<CrashStep> CrashWorkload() {
  const auto push = [](const std::string& s, int n, int seed) {
    return CrashStep{"POST", s, "/transitions", {{"transitions", CrashTransitions(n, seed)}}, 200};
  };
  const auto create = [](const std::string& s) {
    return CrashStep{"POST", s, "", CrashConfig(s), 201};
  };
  const auto refit = [](const std::string& s) {
    return CrashStep{"POST", s, "/refit", nlohmann::json::object(), 200};
  };
  const auto remove = [](const std::string& s) {
    return CrashStep{"DELETE", s, "delete", nullptr, 204};
  };
  CrashStep step{
      "POST", "a", "/step", {{"transition", CrashTransitions(1, 90)[0]}, {"t", 1.0}}, 200};
  return {create("a"),      push("a", 8, 1),  push("a", 8, 2),  refit("a"),  create("b"),
          push("b", 12, 3), remove("b"),      push("a", 20, 4), step,        create("c"),
          push("c", 5, 5),  push("a", 12, 6), refit("a"),       remove("c"), push("a", 6, 7)};
}

}  // namespace sindyrl_test
