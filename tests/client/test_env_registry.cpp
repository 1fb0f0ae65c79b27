// The environments' shared part: the registry, the session problem's writer against the
// problems as the benchmark definition states them (docs/environments.md, written out here
// independently of the ControlProblem), and what each environment declares to the report.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <string>

#include "envs.hpp"

using namespace sindyrl;
using nlohmann::json;

TEST_CASE("the registry lists each environment once, by its own name, in the CLI's order",
          "[envs][registry]") {
  const std::vector<std::string> expected = {"pendulum", "oscillator", "gym-pendulum", "cartpole",
                                             "cart-double-pendulum"};
  CHECK(EnvironmentNames() == expected);
  for (const std::string& name : EnvironmentNames()) CHECK(MakeEnvironment(name)->name() == name);
  CHECK_THROWS_WITH(MakeEnvironment("moon"),
                    "unknown environment 'moon'; expected one of: pendulum, oscillator, "
                    "gym-pendulum, cartpole, cart-double-pendulum");
}

TEST_CASE("the session problem written from the ControlProblem is the benchmark's",
          "[envs][registry]") {
  // The session bodies' problems as the client wrote them by hand before the one writer.
  const std::map<std::string, std::string> expected = {
      {"pendulum",
       R"({"action_bounds":{"high":[4.0],"low":[-4.0]},"action_names":["u"],"angles":[{"cos":"cos_th","sin":"sin_th"}],"cost":{"terms":[{"angle":{"cos":"cos_th","sin":"sin_th"},"target":3.141592653589793,"weight":1.0},{"state":"thdot","target":0.0,"weight":0.1},{"action":"u","weight":0.001}]},"dt":0.05,"name":"pendulum","state_names":["cos_th","sin_th","thdot"]})"},
      {"oscillator",
       R"({"action_bounds":{"high":[4.0],"low":[-4.0]},"action_names":["u"],"cost":{"terms":[{"reference":{"sine":{"amplitude":1.0,"offset":0.0,"period":10.0,"phase":0.0}},"state":"p","weight":1.0},{"action":"u","weight":0.01}]},"dt":0.05,"name":"oscillator","state_names":["p","v"]})"},
      {"gym-pendulum",
       R"({"action_bounds":{"high":[2.0],"low":[-2.0]},"action_names":["u"],"angles":[{"cos":"cos_th","sin":"sin_th"}],"cost":{"terms":[{"angle":{"cos":"cos_th","sin":"sin_th"},"target":0.0,"weight":1.0},{"state":"thdot","target":0.0,"weight":0.1},{"action":"u","weight":0.001}]},"dt":0.05,"name":"gym-pendulum","state_names":["cos_th","sin_th","thdot"]})"},
      {"cartpole",
       R"({"action_bounds":{"high":[10.0],"low":[-10.0]},"action_names":["u"],"angles":[{"cos":"cos_th","sin":"sin_th"}],"cost":{"terms":[{"angle":{"cos":"cos_th","sin":"sin_th"},"target":3.141592653589793,"weight":1.0},{"state":"x","target":0.0,"weight":0.1},{"state":"thdot","target":0.0,"weight":0.01},{"action":"u","weight":0.001}]},"dt":0.05,"name":"cartpole","state_names":["x","xdot","cos_th","sin_th","thdot"]})"},
      {"cart-double-pendulum", R"({"action_bounds":{"high":[20.0],"low":[-20.0]},"action_names":["u"],"angles":[{"cos":"cos_th1","sin":"sin_th1"},{"cos":"cos_th2","sin":"sin_th2"}],"cost":{"terms":[{"angle":{"cos":"cos_th1","sin":"sin_th1"},"target":3.141592653589793,"weight":1.0},{"angle":{"cos":"cos_th2","sin":"sin_th2"},"target":3.141592653589793,"weight":1.0},{"state":"x","target":0.0,"weight":1.0},{"state":"xdot","target":0.0,"weight":0.3},{"state":"th1dot","target":0.0,"weight":0.05},{"state":"th2dot","target":0.0,"weight":0.05},{"action":"u","weight":0.0001}]},"dt":0.05,"name":"cart-double-pendulum","state_names":["x","xdot","cos_th1","sin_th1","cos_th2","sin_th2","th1dot","th2dot"]})"},
  };
  for (const auto& [name, text] : expected) {
    INFO(name);
    const auto env = MakeEnvironment(name);
    CHECK(env->SessionProblem() == json::parse(text));
    CHECK(env->SessionProblem().dump() == text);
  }
}

TEST_CASE("each environment declares its headline measure and the terms of its true dynamics",
          "[envs][registry]") {
  using H = EnvReport::Headline;
  using P = EnvReport::Physics;
  const std::map<std::string, std::pair<H, P>> expected = {
      {"pendulum", {H::kSwingUp, P::kGravityFriction}},
      {"oscillator", {H::kTrackingMse, P::kStiffnessDamping}},
      {"gym-pendulum", {H::kReturn, P::kNone}},
      {"cartpole", {H::kReturn, P::kNone}},
      {"cart-double-pendulum", {H::kNone, P::kNone}},
  };
  for (const std::string& name : EnvironmentNames()) {
    INFO(name);
    const EnvReport r = ReportOf(name);
    CHECK(r.headline == expected.at(name).first);
    CHECK(r.physics == expected.at(name).second);
    CHECK(r.study == (r.physics != P::kNone));
    CHECK(r.stays_upright == (name == "cartpole"));
    CHECK(!r.label.empty());
    // The true terms are over the observation's names, stated where the physics is read.
    const auto obs = MakeEnvironment(name)->observation_names();
    for (const auto& term : r.true_terms) {
      CHECK(std::find(obs.begin(), obs.end(), term.first) != obs.end());
    }
    CHECK(r.true_terms.empty() == (r.physics == P::kNone));
  }
}
