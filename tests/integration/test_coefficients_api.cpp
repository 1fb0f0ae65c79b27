// The additions for coefficients that read as physics, through a live daemon: derivative
// targets, the angle identity, forgetting, ensembles and the planner's uncertainty modes, as
// the session object echoes them, as the model report shows them, and every bad value named.

#include <catch2/catch.hpp>
#include <fstream>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

json Example() {
  return json::parse(
      ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_session.json"));
}

json Transitions() {
  return json::parse(
      ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_transitions.json"));
}

void CheckInvalid(const Reply& r, const std::string& message) {
  INFO(r.text);
  CHECK(r.status == 400);
  CHECK(r.Code() == "invalid_argument");
  CHECK(r.Message().find(message) != std::string::npos);
}

}  // namespace

TEST_CASE("the session object echoes the additions with their defaults", "[coefficients]") {
  Daemon d;
  json c = Example();
  const Reply plain = d.Post("/v1/sessions", c);
  REQUIRE(plain.status == 201);
  const json& m = plain.body["model"];
  CHECK(m["derivative"] == "forward");
  CHECK(m["library"]["angle_identities"] == "reduce");  // the session declares an angle pair
  CHECK(m["library"]["dropped"] == json::array({"sin_th^2"}));
  CHECK_FALSE(m.contains("ensemble"));
  CHECK(plain.body["planner"]["integrator"] == "euler");
  CHECK_FALSE(plain.body["planner"].contains("uncertainty"));
  CHECK_FALSE(plain.body["refit"].contains("half_life"));

  c["model"]["derivative"] = "midpoint";
  c["model"]["library"]["angle_identities"] = "keep";
  c["model"]["ensemble"] = {{"n_models", 7}, {"bagging", false}, {"library_ensemble", true}};
  c["planner"]["integrator"] = "rk4";
  c["planner"]["uncertainty"] = {{"mode", "ts1"}, {"particles", 4}};
  c["refit"]["half_life"] = 120;
  const Reply full = d.Post("/v1/sessions", c);
  INFO(full.text);
  REQUIRE(full.status == 201);
  const json& f = full.body;
  CHECK(f["model"]["derivative"] == "midpoint");
  CHECK(f["model"]["library"]["dropped"] == json::array());
  CHECK(f["model"]["ensemble"] ==
        json::parse(R"({"n_models": 7, "bagging": false, "replace": true, "n_subset": null,
                        "library_ensemble": true, "n_candidates_to_drop": 1,
                        "aggregate": "median", "seed": 0})"));
  CHECK(f["planner"]["integrator"] == "rk4");
  CHECK(f["planner"]["uncertainty"] ==
        json::parse(R"({"mode": "ts1", "particles": 4, "kappa": 1.0, "divergence": "any"})"));
  CHECK(f["refit"]["half_life"] == 120.0);
  // Posting the session object back gives the same configuration (dropped is output only).
  json back = f;
  for (const char* k : {"id", "buffer_size", "model_version", "created_at"}) back.erase(k);
  const Reply again = d.Post("/v1/sessions", back);
  REQUIRE(again.status == 201);
  json a = again.body, b = f;
  for (const char* k : {"id", "created_at"}) a.erase(k), b.erase(k);
  CHECK(a == b);
}

TEST_CASE("bad additions are 400 naming the field and create nothing", "[coefficients]") {
  Daemon d;
  const auto with = [](const std::function<void(json&)>& edit) {
    json c = Example();
    edit(c);
    return c;
  };
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) { c["model"]["derivative"] = "backward"; })),
               "model.derivative must be forward, midpoint or discrete, got \"backward\"");
  CheckInvalid(d.Post("/v1/sessions",
                      with([](json& c) { c["model"]["library"]["angle_identities"] = "drop"; })),
               "model.library.angle_identities must be reduce or keep");
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) {
                        c["model"]["ensemble"] = {{"n_models", 0}};
                      })),
               "model.ensemble.n_models must be an integer from 1 to 1000, got 0");
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) {
                        c["model"]["ensemble"] = {{"bagging", false}};
                      })),
               "model.ensemble.bagging or library_ensemble must be true");
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) {
                        c["model"]["ensemble"] = {{"aggregate", "mode"}};
                      })),
               "model.ensemble.aggregate must be median or mean");
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) {
                        c["planner"]["uncertainty"] = {{"mode", "tsinf"}};
                      })),
               "planner.uncertainty.mode is tsinf, which needs model.ensemble");
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) {
                        c["planner"]["uncertainty"] = {{"mode", "pets"}};
                      })),
               "planner.uncertainty.mode must be aggregate, tsinf, ts1 or mean_std");
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) {
                        c["model"]["ensemble"] = json::object();
                        c["planner"]["uncertainty"] = {{"mode", "tsinf"}, {"particles", 0}};
                      })),
               "planner.uncertainty.particles must be an integer from 1 to 1000, got 0");
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) { c["planner"]["integrator"] = "rk45"; })),
               "planner.integrator must be euler or rk4");
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) { c["refit"]["half_life"] = -3; })),
               "refit.half_life must be a finite number > 0 (transitions), got -3");
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) {
                        c["model"] = {{"kind", "nn"}, {"ensemble", json::object()}};
                      })),
               "model.ensemble applies to model.kind sindy and ls only");
  CheckInvalid(d.Post("/v1/sessions", with([](json& c) {
                        c["model"] = {{"kind", "nn"}, {"derivative", "midpoint"}};
                      })),
               "model.derivative applies to model.kind sindy and ls");
  CHECK(d.Get("/v1/sessions").body["sessions"].empty());
}

TEST_CASE("an ensemble's model report, its members on request, and refits that name draws",
          "[coefficients][ensemble]") {
  Daemon d;
  json c = Example();
  c["model"]["derivative"] = "midpoint";
  c["model"]["ensemble"] = {{"n_models", 6}, {"seed", 3}};
  c["refit"] = {{"every", 0}, {"window", 0}, {"min_samples", 0}};
  const std::string id = d.CreateSession(c);
  REQUIRE(d.Post(S(id, "/transitions"), Transitions()).status == 200);
  const Reply r = d.Post(S(id, "/refit"), json::object());
  INFO(r.text.substr(0, 1500));
  REQUIRE(r.status == 200);
  const json& m = r.body["model"];
  REQUIRE(m.contains("ensemble"));
  CHECK(m["ensemble"]["n_models"] == 6);
  CHECK(m["ensemble"]["coefficients_std"].size() == 3);
  CHECK(m["ensemble"]["inclusion_probability"][2].size() == m["features"].size());
  // Clean data and midpoint targets: the true terms are in every member.
  const auto col = [&](const std::string& f) {
    const auto& names = m["features"];
    return std::find(names.begin(), names.end(), f) - names.begin();
  };
  CHECK(m["ensemble"]["inclusion_probability"][2][col("sin_th")] == 1.0);
  CHECK(m["ensemble"]["inclusion_probability"][0][col("sin_th thdot")] == 1.0);
  CHECK(d.Get(S(id, "/model?members=true")).body["members"].size() == 6);
  CHECK_FALSE(d.Get(S(id, "/model?members=false")).body.contains("members"));
  CheckInvalid(d.Get(S(id, "/model?members=yes")), "members must be true or false");
  CheckInvalid(d.Get(S(id, "/model?verbose=1")), "'verbose' is not a query parameter");

  // Draws named by the caller: every member on rows 0-9 and 20-49 of the window.
  json rows = json::array(), features = json::array();
  json some = json::array();
  for (int i = 0; i < 10; ++i) some.push_back(i);
  for (int i = 20; i < 50; ++i) some.push_back(i);
  for (int k = 0; k < 6; ++k) rows.push_back(some);
  const Reply named = d.Post(S(id, "/refit"), {{"ensemble", {{"rows", rows}}}});
  REQUIRE(named.status == 200);
  CHECK(named.body["model"]["fit"]["samples"] == 300);
  // The same rows for every member: the members agree, so their std is 0 (to rounding).
  for (const auto& row : named.body["model"]["ensemble"]["coefficients_std"]) {
    for (const auto& v : row) CHECK(std::abs(v.get<double>()) < 1e-12);
  }
  CheckInvalid(d.Post(S(id, "/refit"), {{"ensemble", {{"rows", json::array({some})}}}}),
               "ensemble.rows lists 1 members; the session's model.ensemble.n_models is 6");
  json far = rows;
  far[2][0] = 300;
  CheckInvalid(d.Post(S(id, "/refit"), {{"ensemble", {{"rows", far}}}}),
               "ensemble.rows[2] holds row 300; the fit window has rows 0 to 299");
  CheckInvalid(
      d.Post(S(id, "/refit"), {{"ensemble", {{"features", {{0, 0}, {1}, {2}, {3}, {4}, {5}}}}}}),
      "ensemble.features[0] lists a feature twice");
  CHECK(d.Get(S(id)).body["model_version"] == 2);  // the refused refits changed nothing

  // A session without an ensemble refuses draws.
  json single = Example();
  single["refit"] = {{"every", 0}, {"window", 0}, {"min_samples", 0}};
  const std::string plain = d.CreateSession(single);
  REQUIRE(d.Post(S(plain, "/transitions"), Transitions()).status == 200);
  CheckInvalid(d.Post(S(plain, "/refit"), {{"ensemble", {{"rows", rows}}}}),
               "this session has no model.ensemble");
}

TEST_CASE("a discrete session prints PySINDy's discrete lines and predicts by its map",
          "[coefficients]") {
  Daemon d;
  json c = Example();
  c["model"]["derivative"] = "discrete";
  c["model"]["optimizer"]["threshold"] = 0.0025;
  c["refit"] = {{"every", 0}, {"window", 0}, {"min_samples", 0}};
  const std::string id = d.CreateSession(c);
  REQUIRE(d.Post(S(id, "/transitions"), Transitions()).status == 200);
  const Reply r = d.Post(S(id, "/refit"), json::object());
  REQUIRE(r.status == 200);
  const json& eq = r.body["model"]["equations"];
  INFO(eq.dump());
  CHECK(eq[0].get<std::string>().rfind("(cos_th)[k+1] = ", 0) == 0);
  CHECK(eq[2].get<std::string>().rfind("(thdot)[k+1] = -0.490 sin_th[k] +  0.995 thdot[k] +  "
                                       "0.050 u[k]",
                                       0) == 0);
  // The features keep their plain names.
  CHECK(r.body["model"]["features"][3] == "thdot");
  const Reply p = d.Post(S(id, "/predict"), {{"x", {1, 0, 0}}, {"u", {{1}}}});
  REQUIRE(p.status == 200);
  // One map step from rest under u = 1: θ̇ ≈ 0.05·u, not 1 + dt·(...).
  CHECK(p.body["states"][1][2].get<double>() == Approx(0.05).margin(0.005));
}

TEST_CASE("midpoint targets read the physics off clean pendulum data", "[coefficients]") {
  Daemon d;
  json c = Example();
  c["model"]["derivative"] = "midpoint";
  c["refit"] = {{"every", 0}, {"window", 0}, {"min_samples", 0}};
  const std::string id = d.CreateSession(c);
  REQUIRE(d.Post(S(id, "/transitions"), Transitions()).status == 200);
  const Reply r = d.Post(S(id, "/refit"), json::object());
  REQUIRE(r.status == 200);
  CHECK(r.body["model"]["equations"] ==
        json::array({"(cos_th)' = -1.001 sin_th thdot", "(sin_th)' =  1.001 cos_th thdot",
                     "(thdot)' = -9.820 sin_th + -0.100 thdot +  1.002 u"}));
  CHECK(r.body["model"]["fit"]["nonzero"] == 5);
}
