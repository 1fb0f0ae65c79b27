// The "same Ξ as PySINDy" acceptance check: a refit through the API on every case of
// tests/reference/stlsq_cases.json (PySINDy's STLSQ, transcribed in pysindy_reference.py)
// gives the fixture's coefficients to 1e-9 and its equations character for character.

#include <catch2/catch.hpp>

#include "daemon.hpp"

using namespace sindyrl_test;

TEST_CASE("refit through the API matches PySINDy's STLSQ on every reference case", "[reference]") {
  const std::string path = std::string(SINDYRL_SOURCE_DIR) + "/tests/reference/stlsq_cases.json";
  const json fixture = json::parse(ReadFile(path), nullptr, false);
  REQUIRE(fixture.is_object());
  REQUIRE(fixture["cases"].size() >= 5);
  Daemon d;
  for (const json& c : fixture["cases"]) {
    const std::string name = c["name"];
    CAPTURE(name);
    const size_t nu = c["action_names"].size();
    const json config = {
        {"name", name},
        {"state_names", c["state_names"]},
        {"action_names", c["action_names"]},
        {"dt", c["dt"]},
        {"action_bounds",
         {{"low", std::vector<double>(nu, -10.0)}, {"high", std::vector<double>(nu, 10.0)}}},
        {"model", {{"kind", "sindy"}, {"library", c["library"]}, {"optimizer", c["optimizer"]}}},
        {"refit", {{"every", 0}, {"window", 0}, {"min_samples", 0}}},
        {"cost", {{"terms", {{{"state", c["state_names"][0]}}}}}},
    };
    const std::string id = d.CreateSession(config);
    json transitions = json::array();
    for (const json& tr : c["transitions"]) {
      transitions.push_back({{"x", tr["x"]}, {"u", tr["u"]}, {"x_next", tr["x_next"]}});
    }
    const Reply push =
        d.Post("/v1/sessions/" + id + "/transitions", {{"transitions", transitions}});
    REQUIRE(push.status == 200);
    const json& expected = c["expected"];
    const Reply r = d.Post("/v1/sessions/" + id + "/refit", {{"window", 0}});
    INFO(r.text);
    if (transitions.size() < expected["features"].size()) {
      // Fewer samples than features: the contract answers not_ready rather than fit.
      CHECK(r.status == 409);
      CHECK(r.Code() == "not_ready");
      continue;
    }
    REQUIRE(r.status == 200);
    const json& m = r.body["model"];
    CHECK(m["features"] == expected["features"]);
    CHECK(m["equations"] == expected["equations"]);
    CHECK(m["fit"]["samples"] == expected["samples"]);
    CHECK(m["fit"]["nonzero"] == expected["nonzero"]);
    const json& xi = expected["coefficients"];
    REQUIRE(m["coefficients"].size() == xi.size());
    for (size_t i = 0; i < xi.size(); ++i) {
      REQUIRE(m["coefficients"][i].size() == xi[i].size());
      for (size_t j = 0; j < xi[i].size(); ++j) {
        CAPTURE(i, j);
        CHECK(m["coefficients"][i][j].get<double>() ==
              Approx(xi[i][j].get<double>()).margin(1e-9).epsilon(0));
      }
    }
    REQUIRE(d.Delete("/v1/sessions/" + id).status == 204);
  }
}

namespace {

void CheckMatrix(const json& got, const json& want, double tol) {
  REQUIRE(got.size() == want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    REQUIRE(got[i].size() == want[i].size());
    for (size_t j = 0; j < want[i].size(); ++j) {
      CAPTURE(i, j);
      CHECK(got[i][j].get<double>() == Approx(want[i][j].get<double>()).margin(tol).epsilon(tol));
    }
  }
}

}  // namespace

TEST_CASE("a refit naming each member's rows and features reproduces PySINDy's ensemble",
          "[reference][ensemble]") {
  const std::string path = std::string(SINDYRL_SOURCE_DIR) + "/tests/reference/ensemble_cases.json";
  const json fixture = json::parse(ReadFile(path), nullptr, false);
  REQUIRE(fixture.is_object());
  REQUIRE(fixture["cases"].size() >= 4);
  Daemon d;
  for (const json& c : fixture["cases"]) {
    const std::string name = c["name"];
    CAPTURE(name);
    const size_t nu = c["action_names"].size();
    json angles = json::array();
    for (const json& a : c["angles"]) {
      angles.push_back({{"cos", c["state_names"][a[0].get<size_t>()]},
                        {"sin", c["state_names"][a[1].get<size_t>()]}});
    }
    json model = {{"kind", c["kind"]},
                  {"derivative", c["derivative"]},
                  {"library", c["library"]},
                  {"optimizer", c["optimizer"]},
                  {"ensemble", c["ensemble"]}};
    const json config = {
        {"name", name},
        {"state_names", c["state_names"]},
        {"action_names", c["action_names"]},
        {"dt", c["dt"]},
        {"angles", angles},
        {"action_bounds",
         {{"low", std::vector<double>(nu, -10.0)}, {"high", std::vector<double>(nu, 10.0)}}},
        {"model", model},
        {"refit", {{"every", 0}, {"window", 0}, {"min_samples", 0}}},
        {"cost", {{"terms", {{{"state", c["state_names"][0]}}}}}},
    };
    const std::string id = d.CreateSession(config);
    json transitions = json::array();
    for (const json& tr : c["transitions"]) {
      transitions.push_back({{"x", tr["x"]}, {"u", tr["u"]}, {"x_next", tr["x_next"]}});
    }
    REQUIRE(d.Post("/v1/sessions/" + id + "/transitions", {{"transitions", transitions}}).status ==
            200);
    const Reply r = d.Post(
        "/v1/sessions/" + id + "/refit",
        {{"window", 0},
         {"ensemble", {{"rows", c["draws"]["rows"]}, {"features", c["draws"]["features"]}}}});
    INFO(r.text.substr(0, 2000));
    REQUIRE(r.status == 200);
    const json& m = r.body["model"];
    const json& expected = c["expected"];
    CheckMatrix(m["coefficients"], expected["coefficients"], 1e-9);
    REQUIRE(m.contains("ensemble"));
    CHECK(m["ensemble"]["n_models"] == c["ensemble"]["n_models"]);
    CHECK(m["ensemble"]["aggregate"] == c["ensemble"]["aggregate"]);
    CheckMatrix(m["ensemble"]["coefficients_std"], expected["coefficients_std"], 1e-9);
    CheckMatrix(m["ensemble"]["inclusion_probability"], expected["inclusion_probability"], 0);
    CHECK_FALSE(m.contains("members"));  // only when asked
    const Reply with = d.Get("/v1/sessions/" + id + "/model?members=true");
    REQUIRE(with.status == 200);
    REQUIRE(with.body["members"].size() == expected["members"].size());
    for (size_t k = 0; k < expected["members"].size(); ++k) {
      CAPTURE(k);
      CheckMatrix(with.body["members"][k], expected["members"][k], 1e-9);
    }
    REQUIRE(d.Delete("/v1/sessions/" + id).status == 204);
  }
}
