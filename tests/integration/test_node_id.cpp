// sindyrld --node-id NAME: every session id it creates starts with NAME- (so a proxy can route
// by the prefix, docker/nginx.conf); a bad name stops the daemon at start-up.

#include <catch2/catch.hpp>
#include <regex>

#include "daemon.hpp"

using namespace sindyrl_test;

TEST_CASE("sindyrld --node-id starts every session id with the node name", "[daemon][node-id]") {
  Daemon d({"--node-id", "east7"});
  const std::regex id_form("east7-[0-9a-f]{16}");
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) {
    const std::string id = d.CreateSession(LinearConfig());
    CAPTURE(id);
    CHECK(std::regex_match(id, id_form));
    ids.push_back(id);
  }
  // The prefixed id is the id: every route takes it, and the list and Location carry it.
  Reply r = d.Post("/v1/sessions/" + ids[0] + "/transitions", EulerTransitions(20, 0.1, 1));
  CHECK(r.status == 200);
  r = d.Get("/v1/sessions/" + ids[0]);
  REQUIRE(r.status == 200);
  CHECK(r.body["id"] == ids[0]);
  r = d.Get("/v1/sessions");
  REQUIRE(r.status == 200);
  std::vector<std::string> listed;
  for (const auto& s : r.body["sessions"]) listed.push_back(s["id"]);
  CHECK(listed == ids);
  // A session of another node is, here, a session that does not exist.
  r = d.Get("/v1/sessions/west1-0123456789abcdef");
  CHECK(r.status == 404);
  CHECK(r.Code() == "not_found");
  r = d.Delete("/v1/sessions/" + ids[1]);
  CHECK(r.status == 204);
  CHECK(d.Get("/v1/sessions/" + ids[1]).status == 404);
}

TEST_CASE("without --node-id session ids are 16 hex digits as before", "[daemon][node-id]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  CAPTURE(id);
  CHECK(std::regex_match(id, std::regex("[0-9a-f]{16}")));
}

TEST_CASE("a bad --node-id stops sindyrld at start-up naming the problem", "[daemon][node-id]") {
  const std::string name =
      GENERATE(std::string(""), std::string("node-1"), std::string("node_1"), std::string("a b"),
               std::string("n\xc3\xb6"
                           "de"),
               std::string("a/b"), std::string(33, 'a'));
  CAPTURE(name);
  std::string output;
  const int status =
      RunDaemonToExit({"--host", "127.0.0.1", "--port", "0", "--node-id", name}, &output);
  INFO(output);
  CHECK(status > 0);
  CHECK(status != 128 + SIGKILL);
  CHECK(output.find("--node-id") != std::string::npos);
  CHECK(output.find("node id") != std::string::npos);
  CHECK(output.find("listening") == std::string::npos);
}

TEST_CASE("the longest --node-id is accepted", "[daemon][node-id]") {
  const std::string name(32, 'Z');
  Daemon d({"--node-id", name});
  const std::string id = d.CreateSession(LinearConfig());
  CHECK(id.rfind(name + "-", 0) == 0);
  CHECK(id.size() == 32 + 1 + 16);
}
