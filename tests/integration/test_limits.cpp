// The operator's limits and their answers: sessions in all and per tenant, buffer capacity,
// planning budget and history length (429 resource_exhausted naming the field and the flag);
// values the daemon cannot support at all stay 400; a refused creation changes nothing.

#include <catch2/catch.hpp>
#include <fstream>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

void CheckError(const Reply& r, int status, const std::string& code,
                const std::string& message_part) {
  INFO(r.text);
  CHECK(r.status == status);
  REQUIRE(r.body.is_object());
  CHECK(r.body.size() == 1);
  CHECK(r.Code() == code);
  CHECK(r.Message().find(message_part) != std::string::npos);
}

json With(json config, const json& patch) {
  config.merge_patch(patch);
  return config;
}

size_t SessionCount(Daemon& d, const httplib::Headers& auth = {}) {
  return d.Send("GET", "/v1/sessions", "", auth).body["sessions"].size();
}

struct TokenFile {
  explicit TokenFile(const std::string& text) : dir(MakeTempDir()), path(dir + "/tokens") {
    std::ofstream(path) << text;
  }
  ~TokenFile() { RemoveDir(dir); }
  std::string dir, path;
};

}  // namespace

TEST_CASE("sessions past --max-sessions-per-tenant and --max-sessions are 429", "[limits]") {
  TokenFile tokens(
      "token-of-alice-0000000000 alice\ntoken-of-bob-00000000000000 bob\n"
      "token-of-carol-0000000000 carol\n");
  Daemon d({"--tokens", tokens.path, "--max-sessions", "3", "--max-sessions-per-tenant", "2"});
  const httplib::Headers alice = {{"Authorization", "Bearer token-of-alice-0000000000"}};
  const httplib::Headers bob = {{"Authorization", "Bearer token-of-bob-00000000000000"}};
  const httplib::Headers carol = {{"Authorization", "Bearer token-of-carol-0000000000"}};
  const std::string config = LinearConfig().dump();
  const Reply a1 = d.Send("POST", "/v1/sessions", config, alice);
  REQUIRE(a1.status == 201);
  REQUIRE(d.Send("POST", "/v1/sessions", config, alice).status == 201);
  CheckError(d.Send("POST", "/v1/sessions", config, alice), 429, "resource_exhausted",
             "this tenant holds 2 sessions, its limit (--max-sessions-per-tenant)");
  CHECK(SessionCount(d, alice) == 2);
  // Another tenant still has room of its own, until the daemon is full.
  REQUIRE(d.Send("POST", "/v1/sessions", config, bob).status == 201);
  CheckError(d.Send("POST", "/v1/sessions", config, carol), 429, "resource_exhausted",
             "this daemon holds 3 sessions, its limit (--max-sessions)");
  CHECK(SessionCount(d, carol) == 0);
  // Deleting one makes room again.
  REQUIRE(d.Send("DELETE", "/v1/sessions/" + a1.body["id"].get<std::string>(), "", alice).status ==
          204);
  CHECK(d.Send("POST", "/v1/sessions", config, carol).status == 201);
}

TEST_CASE("the anonymous tenant has the per-tenant limit too", "[limits]") {
  Daemon d({"--max-sessions-per-tenant", "1"});
  d.CreateSession(LinearConfig());
  CheckError(d.Post("/v1/sessions", LinearConfig()), 429, "resource_exhausted",
             "--max-sessions-per-tenant");
  CHECK(SessionCount(d) == 1);
}

TEST_CASE("buffer capacity past --max-buffer-capacity is 429 naming the field", "[limits]") {
  Daemon d({"--max-buffer-capacity", "1000"});
  CHECK(d.Post("/v1/sessions", With(LinearConfig(), {{"buffer", {{"capacity", 1000}}}})).status ==
        201);
  CheckError(d.Post("/v1/sessions", With(LinearConfig(), {{"buffer", {{"capacity", 1001}}}})), 429,
             "resource_exhausted",
             "buffer.capacity is 1001; this daemon allows at most 1000 (--max-buffer-capacity)");
  // A dqn agent's replay buffer is a buffer too.
  const json dqn = With(LinearConfig(), {{"agent", {{"kind", "dqn"}, {"buffer_capacity", 1001}}},
                                         {"buffer", {{"capacity", 1000}}}});
  CheckError(d.Post("/v1/sessions", dqn), 429, "resource_exhausted",
             "agent.buffer_capacity is 1001; this daemon allows at most 1000");
  // Beyond what any daemon supports stays a bad argument.
  CheckError(d.Post("/v1/sessions", With(LinearConfig(), {{"buffer", {{"capacity", 100000000}}}})),
             400, "invalid_argument", "buffer.capacity");
  CHECK(SessionCount(d) == 1);
}

TEST_CASE("a planning budget past --max-plan-budget is 429 naming the fields", "[limits]") {
  Daemon d({"--max-plan-budget", "10000"});
  const auto planner = [](const json& p) { return With(LinearConfig(), {{"planner", p}}); };
  CHECK(d.Post("/v1/sessions", planner({{"population", 100}, {"horizon", 100}})).status == 201);
  CheckError(d.Post("/v1/sessions", planner({{"population", 101}, {"horizon", 100}})), 429,
             "resource_exhausted",
             "planner.population × planner.horizon is 10100; this daemon allows at most 10000 "
             "(--max-plan-budget)");
  const json cem = {{"kind", "cem"}, {"population", 50}, {"horizon", 40}, {"seed", 1}};
  CHECK(d.Post("/v1/sessions", planner(With(cem, {{"iterations", 5}}))).status == 201);
  CheckError(d.Post("/v1/sessions", planner(With(cem, {{"iterations", 6}}))), 429,
             "resource_exhausted",
             "planner.population × planner.horizon × planner.iterations is 12000");
  CHECK(SessionCount(d) == 2);
}

TEST_CASE("history_limit past --max-history is 429 naming the field", "[limits]") {
  Daemon d({"--max-history", "5"});
  CHECK(d.Post("/v1/sessions", With(LinearConfig(), {{"history_limit", 5}})).status == 201);
  CheckError(d.Post("/v1/sessions", With(LinearConfig(), {{"history_limit", 6}})), 429,
             "resource_exhausted",
             "history_limit is 6; this daemon allows at most 5 (--max-history)");
  CheckError(d.Post("/v1/sessions", With(LinearConfig(), {{"history_limit", 0}})), 400,
             "invalid_argument", "history_limit");
  CHECK(SessionCount(d) == 1);
}

TEST_CASE("the default limits accept the contract's example and refuse what is past them",
          "[limits]") {
  Daemon d;
  const json example = json::parse(
      ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_session.json"));
  CHECK(d.Post("/v1/sessions", example).status == 201);
  CheckError(d.Post("/v1/sessions", With(example, {{"buffer", {{"capacity", 1000001}}}})), 429,
             "resource_exhausted", "at most 1000000 (--max-buffer-capacity)");
  CheckError(d.Post("/v1/sessions", With(example, {{"history_limit", 101}})), 429,
             "resource_exhausted", "at most 100 (--max-history)");
  CheckError(
      d.Post(
          "/v1/sessions",
          With(example, {{"planner", {{"kind", "cem"}, {"population", 10000}, {"horizon", 250}}}})),
      429, "resource_exhausted", "at most 10000000 (--max-plan-budget)");
  CHECK(SessionCount(d) == 1);
}

TEST_CASE("a body over the limit from a client without a token is 401, not 413", "[limits]") {
  TokenFile tokens("token-of-alice-0000000000 alice\n");
  Daemon d({"--tokens", tokens.path, "--max-body-bytes", "2048"});
  const std::string big = EulerTransitions(40, 0.1, 2).dump();
  REQUIRE(big.size() > 2048);
  CHECK(d.PostText("/v1/sessions", big).status == 401);
  const Reply r =
      d.Send("POST", "/v1/sessions", big, {{"Authorization", "Bearer token-of-alice-0000000000"}});
  CheckError(r, 413, "payload_too_large", "at most 2048 (--max-body-bytes)");
}

TEST_CASE("the limit flags are in --help and refuse values out of range", "[limits]") {
  const std::string dir = MakeTempDir();
  const auto run = [&dir](const std::vector<std::string>& args) {
    std::vector<std::string> full = {SINDYRLD_PATH};
    full.insert(full.end(), args.begin(), args.end());
    Process p(full, dir);
    return p.Wait(10.0);
  };
  CHECK(run({"--help"}) == 0);
  const std::string help = ReadFile(dir + "/stderr.log");
  for (const char* flag :
       {"--tokens", "--max-buffer-capacity", "--max-plan-budget", "--max-history", "--read-timeout",
        "--keep-alive-timeout", "--max-connections", "--max-sessions", "--max-body-bytes",
        "--max-plan-cost", "--max-fit-cells", "--max-train-cost", "--max-threads-per-tenant"}) {
    CAPTURE(flag);
    CHECK(help.find(flag) != std::string::npos);
  }
  CHECK(run({"--max-history", "0"}) != 0);
  CHECK(run({"--max-history", "1001"}) != 0);
  CHECK(run({"--max-buffer-capacity", "0"}) != 0);
  CHECK(run({"--max-plan-budget", "0"}) != 0);
  CHECK(run({"--max-plan-cost", "0"}) != 0);
  CHECK(run({"--max-fit-cells", "0"}) != 0);
  CHECK(run({"--max-train-cost", "0"}) != 0);
  CHECK(run({"--read-timeout", "0"}) != 0);
  CHECK(run({"--keep-alive-timeout", "0"}) != 0);
  CHECK(run({"--max-connections", "0"}) != 0);
  RemoveDir(dir);
}
