// The session list's activity fields (what the dashboard's list shows): last_refit_at and
// act_latency, on a real daemon, before and after fits and actions, and after a restart.

#include <catch2/catch.hpp>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

json Entry(Daemon& d, const std::string& id) {
  const Reply r = d.Get("/v1/sessions");
  REQUIRE(r.status == 200);
  for (const json& s : r.body["sessions"]) {
    if (s["id"] == id) return s;
  }
  FAIL("session " << id << " is not listed");
  return nullptr;
}

}  // namespace

TEST_CASE("session list: last refit time and act latency", "[sessions][activity]") {
  const std::string dir = MakeTempDir();
  std::string id;
  {
    Daemon d({"--data-dir", dir});
    id = d.CreateSession(LinearConfig());
    json s = Entry(d, id);
    CHECK(s["last_refit_at"].is_null());
    CHECK(s["act_latency"] ==
          json{{"count", 0}, {"last", nullptr}, {"recent_mean", nullptr}, {"recent_max", nullptr}});

    REQUIRE(d.Post("/v1/sessions/" + id + "/transitions", EulerTransitions(30, 0.1, 1)).status ==
            200);
    const Reply refit = d.Post("/v1/sessions/" + id + "/refit", json::object());
    REQUIRE(refit.status == 200);
    REQUIRE(d.Post("/v1/sessions/" + id + "/act", {{"x", {0.1, 0.2}}, {"t", 3.0}}).status == 200);
    const json step = {{"transition", {{"x", {0.1, 0.2}}, {"u", {0.5}}, {"x_next", {0.12, 0.25}}}},
                       {"t", 3.1}};
    REQUIRE(d.Post("/v1/sessions/" + id + "/step", step).status == 200);

    s = Entry(d, id);
    const std::string at = s["last_refit_at"];
    CHECK(at.size() == 24);  // 2024-05-01T12:34:56.789Z
    CHECK(at.back() == 'Z');
    CHECK(at >= s["created_at"].get<std::string>());
    const json& act = s["act_latency"];
    CHECK(act["count"] == 2);  // act and step both plan
    CHECK(act["last"].get<double>() > 0);
    CHECK(act["recent_mean"].get<double>() > 0);
    CHECK(act["recent_max"].get<double>() >= act["recent_mean"].get<double>());
  }
  // Restored from disk: the model is there, but no fit was published by this process.
  Daemon d({"--data-dir", dir});
  const json s = Entry(d, id);
  CHECK(s["model_version"] == 1);
  CHECK(s["last_refit_at"].is_null());
  CHECK(s["act_latency"]["count"] == 0);
  RemoveDir(dir);
}
