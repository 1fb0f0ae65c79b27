#pragma once
// What the store's dyna tests share (test_policy_store.cpp, test_policy_restore.cpp): a
// temporary directory, a small dyna session trained in the publishing call, its transitions,
// and the records of a store file.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "codec/session_config_codec.hpp"
#include "store/store_format.hpp"

namespace sindyrl::dyna_store_test {

namespace fs = std::filesystem;
using nlohmann::json;

struct TempDir {
  std::string path;
  TempDir() {
    const fs::path base = fs::is_directory("/dev/shm") ? "/dev/shm" : fs::temp_directory_path();
    std::string tmpl = (base / "sindyrl-dyna-store-XXXXXX").string();
    REQUIRE(mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// A double integrator learned by a linear model; the policy trained in the publishing call.
inline SessionConfig DynaConfig() {
  SessionConfig c = ParseSessionConfig(json::parse(R"({
    "state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
    "action_bounds": {"low": [-1], "high": [1]},
    "model": {"library": {"polynomial_degree": 1}},
    "refit": {"every": 0, "window": 0, "min_samples": 0},
    "planner": {"horizon": 5, "population": 16},
    "cost": {"terms": [{"state": "p"}, {"state": "v", "weight": 0.1}]}})"),
                                       ConfigSource::kRequest);
  c.agent.kind = AgentKind::kDyna;
  DynaOptions& d = c.agent.dyna;
  d.train = DynaOptions::Train::kSync;
  d.steps_per_fit = 200;
  d.trainer.kind = PolicyTrainerOptions::Kind::kGradient;
  d.trainer.policy.hidden = {8};
  d.trainer.rollout_length = 20;
  d.trainer.gradient.horizon = 10;
  d.trainer.gradient.batch = 8;
  d.sparse.samples = 200;  // the library: the default's, degree 3
  REQUIRE_FALSE(c.Validate().has_value());
  return c;
}

inline std::vector<Transition> Transitions(int n) {
  std::vector<Transition> out;
  for (int i = 0; i < n; ++i) {
    Transition tr;
    const double p = std::sin(0.7 * i), v = std::cos(1.3 * i), u = std::sin(0.31 * i + 1);
    tr.x = Eigen::Vector2d(p, v);
    tr.u = Eigen::VectorXd::Constant(1, u);
    tr.x_next = Eigen::Vector2d(p + 0.1 * v, v + 0.1 * u);
    out.push_back(tr);
  }
  return out;
}

// The payloads of a file's records of `type`, in order.
inline std::vector<std::string> Records(const std::string& path, std::string_view magic,
                                        uint8_t type) {
  std::vector<std::string> out;
  ScanRecords(path, magic, [&](uint8_t t, std::string_view p) {
    if (t == type) out.emplace_back(p);
  });
  return out;
}

}  // namespace sindyrl::dyna_store_test
