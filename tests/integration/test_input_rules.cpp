// Input rules a hostile client tests, on a live daemon: a NUL in a body, client text echoed
// in messages, oversized bodies answered 413 rather than reset, one rule for query
// parameters on every route, and time going backwards inside a session.

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

void CheckInvalid(const Reply& r, const std::string& message) {
  INFO(r.text);
  CHECK(r.status == 400);
  CHECK(r.Code() == "invalid_argument");
  CHECK(r.Message() == message);
}

void CheckInvalidJson(const Reply& r) {
  INFO(r.text);
  CHECK(r.status == 400);
  CHECK(r.Code() == "invalid_json");
  CHECK(r.Message().find("NUL byte") != std::string::npos);
}

// The text with a NUL and then `tail` after it.
std::string WithNul(const std::string& text, const std::string& tail) {
  return text + std::string(1, '\0') + tail;
}

}  // namespace

TEST_CASE("a NUL byte anywhere in a body is invalid_json and changes nothing", "[input]") {
  Daemon d;
  const std::string config = LinearConfig().dump();
  CheckInvalidJson(d.PostText("/v1/sessions", WithNul(config, "garbage")));
  CheckInvalidJson(d.PostText("/v1/sessions", WithNul(config, config)));
  CHECK(d.Get("/v1/sessions").body["sessions"].empty());

  const std::string id = d.CreateSession(LinearConfig());
  const std::string two = EulerTransitions(2, 0.1, 1).dump();
  // The simdjson fast path and the general path alike: a second object after the NUL too.
  CheckInvalidJson(d.PostText(S(id, "/transitions"), WithNul(two, "garbage")));
  CheckInvalidJson(d.PostText(S(id, "/transitions"), WithNul(two, two)));
  CheckInvalidJson(d.PostText(S(id, "/transitions"), WithNul(" ", two)));
  CHECK(d.Get(S(id)).body["buffer_size"] == 0);

  CheckInvalidJson(d.PostText(S(id, "/act"), WithNul(R"({"x":[1,0]})", "garbage")));
  CheckInvalidJson(d.PostText(S(id, "/predict"), WithNul(R"({"x":[1,0],"u":[[0]]})", "")));
  CheckInvalidJson(d.PostText(S(id, "/refit"), WithNul("", "")));
  // Inside a string, where JSON wants \u0000.
  CheckInvalidJson(d.PostText("/v1/sessions", R"({"name": "a)" + WithNul("", R"(b"})")));
  CHECK(d.Get("/v1/sessions").body["sessions"].size() == 1);
  CHECK(d.Get(S(id)).body["buffer_size"] == 0);
  // The same bodies without the NUL are what they always were.
  CHECK(d.PostText(S(id, "/transitions"), two).status == 200);
  CHECK(d.PostText(S(id, "/act"), R"({"x":[1,0]})").status == 200);
}

TEST_CASE("client text in a message is escaped, so it is whole", "[input]") {
  Daemon d;
  json c = LinearConfig();
  c["state_names"] = {std::string("c\0", 2), "v"};
  CheckInvalid(d.Post("/v1/sessions", c),
               "state_names[0] ('c\\u0000') must be a name of letters, digits and '_' that does "
               "not start with a digit");
  c = LinearConfig();
  c["state_names"] = {"p", std::string("v\n\x1f\x7f", 4)};
  CheckInvalid(d.Post("/v1/sessions", c),
               "state_names[1] ('v\\u000A\\u001F\\u007F') must be a name of letters, digits and "
               "'_' that does not start with a digit");
  c = LinearConfig();
  c["cost"]["terms"][0]["state"] = std::string("p\0q", 3);
  CheckInvalid(d.Post("/v1/sessions", c),
               "cost.terms[0].state ('p\\u0000q') is not one of state_names");
  c = LinearConfig();
  c["model"]["library"]["terms"] = {std::string("p*w\0", 4)};
  const Reply term = d.Post("/v1/sessions", c);
  CHECK(term.status == 400);
  CHECK(term.Message().find("('p*w\\u0000') at position") != std::string::npos);
  // Keys: an unknown one, and one given twice.
  c = LinearConfig();
  c[std::string("a\0b", 3)] = 1;
  CheckInvalid(d.Post("/v1/sessions", c), "a\\u0000b is not a known field");
  CheckInvalid(d.PostText("/v1/sessions", R"({"x\u0000": 1, "x\u0000": 2})"),
               "x\\u0000 is given more than once; each key may appear once per object");
  // UTF-8 stays as it was written.
  c = LinearConfig();
  c["state_names"] = {"θ\t", "v"};
  CheckInvalid(d.Post("/v1/sessions", c),
               "state_names[0] ('θ\\u0009') must be a name of letters, digits and '_' that does "
               "not start with a digit");
}

TEST_CASE("query parameters: one rule on every route", "[input]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  // Every GET route, none of which takes x.
  const std::vector<std::string> routes = {"/healthz",
                                           "/metrics",
                                           "/v1/version",
                                           "/v1/sessions",
                                           S(id),
                                           S(id, "/transitions"),
                                           S(id, "/model"),
                                           S(id, "/model/history"),
                                           S(id, "/events"),
                                           "/ui",
                                           "/ui/sessions/" + id,
                                           "/ui/assets/app.mjs"};
  for (const std::string& route : routes) {
    CAPTURE(route);
    const Reply r = d.Get(route + "?x=1");
    CHECK(r.status == 400);
    CHECK(r.Code() == "invalid_argument");
    CHECK(r.Message().rfind("'x' is not a query parameter of this endpoint (it takes ", 0) == 0);
  }
  CheckInvalid(d.Get(S(id, "/model/history?x=1")),
               "'x' is not a query parameter of this endpoint (it takes none)");
  CheckInvalid(d.Get(S(id, "/model?members=true&members=false")),
               "members is given more than once");
  CheckInvalid(d.Get(S(id, "/transitions?start=1&start=2")), "start is given more than once");
  CheckInvalid(d.Get(S(id, "/transitions?limit=x")),
               "limit must be an integer from 1 to 10000, not 'x'");
  CheckInvalid(d.Get(S(id, "/transitions?limit=99999999999999999999")),
               "limit must be from 1 to 10000, not 99999999999999999999");
  CheckInvalid(d.Post(S(id, "/act?x=1"), {{"x", {1, 0}}}),
               "'x' is not a query parameter of this endpoint (it takes none)");
  // Checked before the session is looked up, and before anything is stored.
  CheckInvalid(d.Get(S("nosuch", "/model?x=1")),
               "'x' is not a query parameter of this endpoint (it takes members)");
  CHECK(d.Post(S(id, "/transitions?x=1"), EulerTransitions(3, 0.1, 1)).status == 400);
  CHECK(d.Get(S(id)).body["buffer_size"] == 0);
  // A parameter's bytes are shown as they were sent.
  CheckInvalid(d.Get(S(id, "/model?members=tr%00ue")),
               "members must be true or false, not 'tr%00ue'");
  CheckInvalid(d.Get(S(id, "/model?a%0Ab=1")),
               "'a%0Ab' is not a query parameter of this endpoint (it takes members)");
  // The declared ones still work.
  CHECK(d.Get(S(id, "/transitions?start=0&limit=5")).status == 200);
  CHECK(d.Get("/v1/sessions").status == 200);
}

TEST_CASE("a t below the previous transition's starts an episode: stored as given", "[input]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  // Two episodes of three steps, as `sindyrl run --episodes 2` sends them (t from 0 each
  // time), the second one's last transition without t.
  json first = EulerTransitions(3, 0.1, 1);
  json second = EulerTransitions(3, 0.1, 2);
  second["transitions"][2].erase("t");
  REQUIRE(d.Post(S(id, "/transitions"), first).status == 200);
  const Reply r = d.Post(S(id, "/transitions"), second);
  REQUIRE(r.status == 200);
  CHECK(r.body["accepted"] == 3);
  CHECK(r.body["buffer_size"] == 6);
  // A boundary inside one request too.
  json both = EulerTransitions(2, 0.1, 3, 5.0);
  both["transitions"].push_back(EulerTransitions(1, 0.1, 4, 1.0)["transitions"][0]);
  REQUIRE(d.Post(S(id, "/transitions"), both).status == 200);
  const json page = d.Get(S(id, "/transitions")).body["transitions"];
  REQUIRE(page.size() == 9);
  std::vector<double> t;
  for (const json& tr : page) t.push_back(tr["t"].get<double>());
  // Push order; the missing t continues the episode it is in (its previous t + dt).
  const std::vector<double> want = {0.0, 0.1, 0.2, 0.0, 0.1, 0.2, 5.0, 5.1, 1.0};
  REQUIRE(t.size() == want.size());
  for (size_t i = 0; i < t.size(); ++i) CHECK(t[i] == Approx(want[i]).margin(1e-12));
  // Each transition is a row of its own: the fit recovers the dynamics across boundaries.
  const Reply fit = d.Post(S(id, "/refit"), json::object());
  REQUIRE(fit.status == 200);
  CHECK(fit.body["model"]["fit"]["samples"] == 9);
  for (const json& rmse : fit.body["model"]["fit"]["rmse"]) CHECK(rmse.get<double>() < 1e-6);
}

TEST_CASE("a body over --max-body-bytes is answered 413 while the client still sends it",
          "[input]") {
  // Over the old drain (4 MiB) and the socket buffers, within four times the limit.
  Daemon d({"--max-body-bytes", "4194304"});
  const std::string id = d.CreateSession(LinearConfig());
  const std::string body(15u << 20, ' ');
  for (int i = 0; i < 3; ++i) {
    const Reply r = d.PostText(S(id, "/transitions"), body);
    INFO(r.text);
    CHECK(r.status == 413);
    CHECK(r.Code() == "payload_too_large");
  }
  CHECK(d.Get(S(id)).body["buffer_size"] == 0);
}
