// The report's "Recovered parameters" reads physics off models as the daemon serves them.
#include <catch2/catch.hpp>
#include <cmath>

#include "envs.hpp"
#include "paper/paper.hpp"
#include "paper/parameters.hpp"
#include "runner.hpp"

namespace sindyrl {
namespace {

using nlohmann::json;

const Experiment& Find(const std::string& id) {
  for (const Experiment& e : Experiments()) {
    if (e.id == id) return e;
  }
  FAIL("no experiment " << id);
  return Experiments().front();
}

json PendulumModel(double sin_coef, double thdot_coef, double spurious) {
  // features: 1, sin_th, thdot, u, sin_th thdot, cos_th thdot
  return {
      {"state_names", {"cos_th", "sin_th", "thdot"}},
      {"features", {"1", "sin_th", "thdot", "u", "sin_th thdot", "cos_th thdot"}},
      {"coefficients",
       {{0, 0, 0, 0, -1.0, 0}, {spurious, 0, 0, 0, 0, 1.0}, {0, sin_coef, thdot_coef, 1.0, 0, 0}}}};
}

TEST_CASE("pendulum g and b, continuous and discrete, and the spurious terms", "[paper]") {
  RunResult r;
  r.models = json::array({{{"step", 400}, {"model", PendulumModel(-9.81, -0.1, 0.2)}}});
  const json p = RunParameters(Find("pendulum-sindy-midpoint"), r);
  CHECK(p["derivative"] == "midpoint");
  CHECK(p["g"].get<double>() == Approx(9.81));
  CHECK(p["b"].get<double>() == Approx(0.1));
  CHECK(p["spurious_terms"] == 1);  // the constant in (sin_th)'
  CHECK(p["missing_true_terms"] == 0);

  // A map: thdot[k+1] = thdot[k] + dt·(−g sin − b thdot + u), and the own terms are true.
  json map = PendulumModel(-9.81 * 0.05, 1.0 - 0.1 * 0.05, 0.0);
  map["features"] = {"cos_th", "sin_th", "thdot", "u", "sin_th thdot", "cos_th thdot"};
  map["coefficients"] = {{1.0, 0, 0, 0, -0.05, 0},
                         {0, 1.0, 0, 0, 0, 0.05},
                         {0, -9.81 * 0.05, 1.0 - 0.1 * 0.05, 0.05, 0, 0}};
  r.models = json::array({{{"step", 400}, {"model", map}}});
  const json d = RunParameters(Find("pendulum-sindy-discrete"), r);
  CHECK(d["g"].get<double>() == Approx(9.81));
  CHECK(d["b"].get<double>() == Approx(0.1));
  CHECK(d["spurious_terms"] == 0);
}

TEST_CASE("oscillator steady-phase estimates and the ramp lag of a delayed estimate", "[paper]") {
  // Estimates that follow the true ω² exactly 1.5 s late, published every 10 steps.
  RunResult r;
  r.models = json::array();
  for (int step = 10; step <= 1000; step += 10) {
    const double t = step * 0.05;
    const double w2 = OscillatorOmega2(std::max(0.0, t - 1.5));
    const double gamma = t >= 30 ? 0.3 : 0.5;
    r.models.push_back({{"step", step},
                        {"model",
                         {{"state_names", {"p", "v"}},
                          {"features", {"p", "v", "u"}},
                          {"coefficients", {{0, 1.0, 0}, {-w2, -gamma, 1.0}}}}}});
  }
  const json p = RunParameters(Find("oscillator-sindy-forget"), r);
  CHECK(p["omega2_ramp_lag_s"].get<double>() == Approx(1.5).margin(1e-9));
  CHECK(p["omega2_steady"].get<double>() == Approx(2.0));
  CHECK(p["gamma_steady"].get<double>() == Approx(0.3));
  CHECK(p["spurious_terms"] == 0);
}

TEST_CASE("ensemble inclusion: the weakest true term and the spurious terms above one half",
          "[paper]") {
  json model = PendulumModel(-9.81, -0.1, 0.2);
  model["ensemble"] = {
      {"inclusion_probability",
       {{0, 0, 0, 0, 1.0, 0}, {0.7, 0, 0.3, 0, 0, 0.95}, {0, 1.0, 0.9, 1.0, 0, 0}}}};
  RunResult r;
  r.models = json::array({{{"step", 400}, {"model", model}}});
  const json p = RunParameters(Find("pendulum-ensemble"), r);
  CHECK(p["min_true_inclusion"].get<double>() == Approx(0.9));
  CHECK(p["spurious_over_half"] == 1);
  REQUIRE(p["top_spurious"].size() == 2);
  CHECK(p["top_spurious"][0]["term"] == "(sin_th)' 1");
  CHECK(p["top_spurious"][0]["inclusion"].get<double>() == Approx(0.7));
}

TEST_CASE("runs without a sparse model have no parameters", "[paper]") {
  RunResult r;
  CHECK(RunParameters(Find("pendulum-sindy"), r).is_null());
  r.models = json::array({{{"step", 1}, {"model", {{"features", nullptr}}}}});
  CHECK(RunParameters(Find("oscillator-nn"), r).is_null());
  CHECK(RunParameters(Find("oscillator-sindy"), r).is_null());
}

}  // namespace
}  // namespace sindyrl
