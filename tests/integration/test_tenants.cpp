// Tenants: bearer tokens from --tokens, 401 without or with a wrong one, the token file's
// validation, and isolation: another tenant's session is, on every route, one that does not
// exist.

#include <catch2/catch.hpp>
#include <fstream>
#include <regex>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

const std::string kAlice = "alice-token-0123456789abcdef";
const std::string kAlice2 = "alice-second-token-ZYXWVUTSRQ";
const std::string kBob = "bob-token-fedcba9876543210xyz";

// A token file in a temporary directory, removed at the end.
struct TokenFile {
  explicit TokenFile(const std::string& text) : dir(MakeTempDir()), path(dir + "/tokens") {
    std::ofstream(path) << text;
  }
  ~TokenFile() { RemoveDir(dir); }
  std::string dir, path;
};

const char* kTokens =
    "# tenants of the tests\n"
    "alice-token-0123456789abcdef alice\n"
    "\n"
    "  alice-second-token-ZYXWVUTSRQ   alice   # rotation: a second token\n"
    "bob-token-fedcba9876543210xyz\tbob\r\n";

httplib::Headers Bearer(const std::string& token) { return {{"Authorization", "Bearer " + token}}; }

Reply As(Daemon& d, const std::string& token, const std::string& method, const std::string& path,
         const json& body = nullptr) {
  return d.Send(method, path, body.is_null() ? "" : body.dump(), Bearer(token));
}

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

// Every route of the contract, with a body each POST accepts in shape.
struct RouteCase {
  std::string method;
  std::string path;  // {id} replaced by the session id
  json body;
};

std::vector<RouteCase> SessionRoutes(const std::string& id) {
  return {
      {"GET", S(id), nullptr},
      {"POST", S(id, "/transitions"), EulerTransitions(3, 0.1, 9)},
      {"GET", S(id, "/transitions"), nullptr},
      {"POST", S(id, "/refit"), json::object()},
      {"GET", S(id, "/model"), nullptr},
      {"GET", S(id, "/model/history"), nullptr},
      {"POST", S(id, "/act"), {{"x", {0.1, 0.0}}}},
      {"POST", S(id, "/predict"), {{"x", {0.1, 0.0}}, {"u", {{0.0}}}}},
      {"POST",
       S(id, "/step"),
       {{"transition", {{"x", {0.0, 0.0}}, {"u", {0.0}}, {"x_next", {0.0, 0.0}}}}, {"t", 0.1}}},
      {"DELETE", S(id), nullptr},
  };
}

}  // namespace

TEST_CASE("without --tokens the daemon serves one anonymous tenant and says so", "[tenants]") {
  Daemon d;
  CHECK(d.log().find("no --tokens: one anonymous tenant") != std::string::npos);
  const std::string id = d.CreateSession(LinearConfig());
  CHECK(d.Get(S(id)).status == 200);
  CHECK(d.Get("/v1/sessions").body["sessions"].size() == 1);
  // A token is ignored rather than refused: there is nothing to check it against.
  CHECK(As(d, "whatever-token-0000000000", "GET", S(id)).status == 200);
}

TEST_CASE("with --tokens every route but healthz needs a valid bearer token", "[tenants]") {
  TokenFile tokens(kTokens);
  Daemon d({"--tokens", tokens.path});
  CHECK(d.log().find("bearer tokens required: 3 tokens for 2 tenants") != std::string::npos);
  const Reply created = As(d, kAlice, "POST", "/v1/sessions", LinearConfig());
  REQUIRE(created.status == 201);
  const std::string id = created.body["id"];

  CHECK(d.Get("/healthz").status == 200);
  std::vector<RouteCase> routes = SessionRoutes(id);
  routes.push_back({"GET", "/v1/sessions", nullptr});
  routes.push_back({"POST", "/v1/sessions", LinearConfig()});
  routes.push_back({"GET", "/v1/version", nullptr});
  routes.push_back({"GET", "/metrics", nullptr});
  routes.push_back({"GET", "/no/such/route", nullptr});
  routes.push_back({"OPTIONS", "/v1/sessions", nullptr});
  const std::vector<httplib::Headers> wrong = {
      {},
      {{"Authorization", "Bearer " + kAlice.substr(0, kAlice.size() - 1) + "g"}},  // last char
      {{"Authorization", "Bearer " + kAlice.substr(0, kAlice.size() - 1)}},        // a prefix
      {{"Authorization", "Bearer " + kAlice + "0"}},                               // longer
      {{"Authorization", "Bearer " + kAlice + kBob}},
      {{"Authorization", "Basic " + kAlice}},
      {{"Authorization", "Bearer"}},
      {{"Authorization", "Bearer "}},
      {{"Authorization", kAlice}},
      {{"Authorization", "Bearer alice"}},  // the tenant's name is not its token
      {{"X-Tenant", "alice"}},
  };
  for (const RouteCase& r : routes) {
    for (size_t k = 0; k < wrong.size(); ++k) {
      CAPTURE(r.method, r.path, k);
      const Reply reply = d.Send(r.method, r.path, r.body.is_null() ? "" : r.body.dump(), wrong[k]);
      INFO(reply.text);
      CHECK(reply.status == 401);
      CHECK(reply.Code() == "unauthorized");
      CHECK(reply.body.size() == 1);
      CHECK(reply.Header("WWW-Authenticate").rfind("Bearer realm=\"sindyrld\"", 0) == 0);
      // RFC 6750: error="invalid_token" only when a token was sent.
      const bool sent = wrong[k].count("Authorization") > 0;
      CHECK((reply.Header("WWW-Authenticate").find("invalid_token") != std::string::npos) == sent);
    }
  }
  // The refused requests changed nothing.
  const Reply list = As(d, kAlice, "GET", "/v1/sessions");
  REQUIRE(list.status == 200);
  CHECK(list.body["sessions"].size() == 1);
  CHECK(As(d, kAlice, "GET", S(id)).body["buffer_size"] == 0);
  // The scheme is case-insensitive and surrounding blanks do not matter (RFC 7235).
  CHECK(d.Send("GET", S(id), "", {{"Authorization", "bearer   " + kAlice + " "}}).status == 200);
  // A second token of the same tenant sees the same sessions.
  CHECK(As(d, kAlice2, "GET", S(id)).status == 200);
  CHECK(As(d, kAlice2, "GET", "/v1/sessions").body["sessions"].size() == 1);
}

TEST_CASE("another tenant's session is not found on every session route and never listed",
          "[tenants]") {
  TokenFile tokens(kTokens);
  Daemon d({"--tokens", tokens.path});
  const Reply created = As(d, kAlice, "POST", "/v1/sessions", LinearConfig());
  REQUIRE(created.status == 201);
  const std::string id = created.body["id"];
  REQUIRE(As(d, kAlice, "POST", S(id, "/transitions"), EulerTransitions(30, 0.1, 1)).status == 200);
  REQUIRE(As(d, kAlice, "POST", S(id, "/refit"), json::object()).status == 200);
  const json before = As(d, kAlice, "GET", S(id)).body;
  const json model_before = As(d, kAlice, "GET", S(id, "/model")).body;
  REQUIRE(before["buffer_size"] == 30);
  REQUIRE(before["model_version"] == 1);

  const Reply bobs = As(d, kBob, "POST", "/v1/sessions", LinearConfig());
  REQUIRE(bobs.status == 201);
  const std::string bob_id = bobs.body["id"];

  // An id of the same shape that nobody holds: bob's answers for alice's session must not
  // differ from these (no existence oracle), apart from the id in the message.
  const std::string nobody = id == "0123456789abcdef" ? "fedcba9876543210" : "0123456789abcdef";
  for (const RouteCase& r : SessionRoutes(id)) {
    CAPTURE(r.method, r.path);
    const Reply reply = As(d, kBob, r.method, r.path, r.body);
    INFO(reply.text);
    CHECK(reply.status == 404);
    CHECK(reply.Code() == "not_found");
    CHECK(reply.Message() == "no session '" + id + "'");
    std::string other_path = r.path;
    other_path.replace(other_path.find(id), id.size(), nobody);
    const Reply absent = As(d, kBob, r.method, other_path, r.body);
    CHECK(absent.status == reply.status);
    CHECK(std::regex_replace(absent.text, std::regex(nobody), id) == reply.text);
  }
  // Bob lists only his own; alice only hers.
  const Reply bob_list = As(d, kBob, "GET", "/v1/sessions");
  REQUIRE(bob_list.body["sessions"].size() == 1);
  CHECK(bob_list.body["sessions"][0]["id"] == bob_id);
  const Reply alice_list = As(d, kAlice2, "GET", "/v1/sessions");
  REQUIRE(alice_list.body["sessions"].size() == 1);
  CHECK(alice_list.body["sessions"][0]["id"] == id);
  // Nothing bob sent reached alice's session (no transitions, refit, step or delete).
  const json after = As(d, kAlice, "GET", S(id)).body;
  CHECK(after == before);
  CHECK(As(d, kAlice, "GET", S(id, "/model")).body == model_before);
  // And the other way round.
  CHECK(As(d, kAlice, "GET", S(bob_id)).status == 404);
  CHECK(As(d, kAlice, "DELETE", S(bob_id)).status == 404);
  CHECK(As(d, kBob, "GET", S(bob_id)).status == 200);
  // The owner still has every route.
  for (const RouteCase& r : SessionRoutes(id)) {
    CAPTURE(r.method, r.path);
    const Reply reply = As(d, kAlice, r.method, r.path, r.body);
    INFO(reply.text);
    CHECK(reply.status / 100 == 2);
  }
  CHECK(As(d, kAlice, "GET", S(id)).status == 404);  // deleted by its owner, last
}

TEST_CASE("tokens never appear in the log", "[tenants]") {
  TokenFile tokens(kTokens);
  Daemon d({"--tokens", tokens.path, "--log-level", "debug"});
  const std::string wrong = "not-a-real-token-but-secret-looking";
  REQUIRE(As(d, kAlice, "POST", "/v1/sessions", LinearConfig()).status == 201);
  REQUIRE(As(d, kBob, "GET", "/v1/sessions").status == 200);
  REQUIRE(As(d, wrong, "GET", "/v1/sessions").status == 401);
  REQUIRE(d.Send("GET", "/v1/sessions?token=" + kBob, "").status == 401);
  REQUIRE(d.process().Stop(SIGTERM) == 0);
  const std::string log = d.log();
  INFO(log);
  for (const std::string& secret : {kAlice, kAlice2, kBob, wrong}) {
    CHECK(log.find(secret) == std::string::npos);
  }
  // The access log names the tenant (not a secret), and the 401s.
  CHECK(log.find("\"POST /v1/sessions\" 201") != std::string::npos);
  CHECK(log.find("tenant=alice") != std::string::npos);
  CHECK(log.find("tenant=bob") != std::string::npos);
  CHECK(std::regex_search(log, std::regex("\"GET /v1/sessions\" 401 [0-9]+us\n")));
}

TEST_CASE("a bad token file stops the daemon at start-up with the line and without the token",
          "[tenants]") {
  struct Case {
    std::string text;
    std::string message;
  };
  const std::string secret = "SECRET0123456789abcdef";
  const std::vector<Case> cases = {
      {"", "holds no tokens"},
      {"# only a comment\n\n", "holds no tokens"},
      {"shorttoken alice\n", ":1: the token has 10 characters; at least 16"},
      {"# c\n" + secret + " alice\n" + secret + " bob\n", ":3: repeats the token of line 2"},
      {secret + "\n", ":1: expected TOKEN TENANT, got 1 field"},
      {secret + " alice bob\n", ":1: expected TOKEN TENANT, got 3 fields"},
      {secret + "! alice\n", ":1: the token's character 23 is not one of"},
      {secret + " ali/ce\n", ":1: the tenant name 'ali/ce' may hold only"},
      {secret + " anonymous\n", ":1: the tenant name 'anonymous' is reserved"},
      {secret + " " + std::string(65, 'a') + "\n", ":1: the tenant name has 65 characters"},
      {std::string(257, 'x') + " alice\n", ":1: the token has 257 characters; at most 256"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.text);
    TokenFile tokens(c.text);
    std::string output;
    CHECK(RunDaemonToExit({"--port", "0", "--tokens", tokens.path}, &output) == 1);
    INFO(output);
    CHECK(output.find("--tokens: " + tokens.path) != std::string::npos);
    CHECK(output.find(c.message) != std::string::npos);
    CHECK(output.find(secret) == std::string::npos);
    CHECK(output.find("listening") == std::string::npos);
  }
  std::string output;
  CHECK(RunDaemonToExit({"--port", "0", "--tokens", "/nonexistent/tokens"}, &output) == 1);
  CHECK(output.find("cannot read the token file /nonexistent/tokens") != std::string::npos);
}

TEST_CASE("a token file readable by others starts with a warning", "[tenants]") {
  TokenFile tokens(kTokens);
  REQUIRE(chmod(tokens.path.c_str(), 0644) == 0);
  Daemon d({"--tokens", tokens.path});
  CHECK(d.log().find("readable by group or others") != std::string::npos);
  REQUIRE(chmod(tokens.path.c_str(), 0600) == 0);
  Daemon quiet({"--tokens", tokens.path});
  CHECK(quiet.log().find("readable by group or others") == std::string::npos);
}
