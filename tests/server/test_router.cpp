// The router (server/app/router.hpp) on a real registry and Api: matching per decoded
// segment, 404/405/OPTIONS, and the one mapping of errors to the contract.

#include "app/router.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "app/request_gate.hpp"
#include "http/request_parser.hpp"

using nlohmann::json;
using sindyrl::HttpRequest;
using sindyrl::HttpResponse;

namespace {

// A parsed request, as the connection hands it over.
HttpRequest Parse(const std::string& method, const std::string& target,
                  const std::string& body = "") {
  sindyrl::RequestParser p;
  const std::string text = method + " " + target + " HTTP/1.1\r\nHost: x\r\nContent-Length: " +
                           std::to_string(body.size()) + "\r\n\r\n" + body;
  size_t used = 0;
  REQUIRE(p.Feed(text, &used) == sindyrl::RequestParser::Status::kHeadComplete);
  p.ReadBody();
  REQUIRE(p.Feed(std::string_view(text).substr(used), &used) ==
          sindyrl::RequestParser::Status::kMessageComplete);
  HttpRequest r = p.request();
  r.tenant = sindyrl::kAnonymousTenant;
  return r;
}

struct Fixture {
  sindyrl::SessionRegistry registry;
  sindyrl::Metrics metrics;
  sindyrl::Api api{&registry, &metrics};
  sindyrl::Router router{&api, &metrics, &registry};

  HttpResponse Send(const std::string& method, const std::string& target,
                    const std::string& body = "") {
    HttpRequest r = Parse(method, target, body);
    router.Match(r);
    return router.Handle(r);
  }
};

json Body(const HttpResponse& r) { return json::parse(r.body); }

const char* kConfig = R"({"state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
  "action_bounds": {"low": [-1], "high": [1]}, "cost": {"terms": [{"state": "p"}]}})";

}  // namespace

TEST_CASE("each core error code has its contract status", "[http][router]") {
  using sindyrl::ErrorCode;
  CHECK(sindyrl::HttpStatusOf(ErrorCode::kInvalidArgument) == 400);
  CHECK(sindyrl::HttpStatusOf(ErrorCode::kNotFound) == 404);
  CHECK(sindyrl::HttpStatusOf(ErrorCode::kNotReady) == 409);
  CHECK(sindyrl::HttpStatusOf(ErrorCode::kResourceExhausted) == 429);
  CHECK(sindyrl::HttpStatusOf(ErrorCode::kInternal) == 500);
}

TEST_CASE("routes match per decoded segment and ids are shown safely", "[http][router]") {
  Fixture f;
  const HttpResponse created = f.Send("POST", "/v1/sessions", kConfig);
  REQUIRE(created.status == 201);
  const std::string id = Body(created)["id"];
  CHECK(f.Send("GET", "/v1/sessions/" + id).status == 200);
  CHECK(f.Send("GET", "/v1/%73essions/" + id).status == 200);  // %73 is 's'
  CHECK(f.Send("POST", "/v1/sessions/" + id + "/%61ct", R"({"x": [0, 0]})").status == 200);

  // An encoded '/' stays in its segment: the id "a/b", not a route with more segments.
  HttpResponse r = f.Send("GET", "/v1/sessions/a%2Fb/model");
  CHECK(r.status == 404);
  CHECK(Body(r)["error"]["message"] == "no session 'a/b'");
  HttpRequest matched = Parse("GET", "/v1/sessions/a%2Fb/model");
  f.router.Match(matched);
  CHECK(f.router.RouteName(matched.route) == "/v1/sessions/{id}/model");
  CHECK(f.router.SessionId(matched) == "a/b");

  // A %00 in an id does not cut the message short (issue 13), nor does any other byte.
  r = f.Send("GET", "/v1/sessions/ab%00cd");
  CHECK(r.status == 404);
  CHECK(Body(r)["error"]["message"] == "no session 'ab%00cd'");
  r = f.Send("GET", "/v1/sessions/%0A%C3%A9%7F");
  CHECK(Body(r)["error"]["message"] == "no session '%0A%C3%A9%7F'");
  r = f.Send("DELETE", "/v1/sessions/" + std::string(100, 'a'));
  CHECK(Body(r)["error"]["message"] == "no session '" + std::string(61, 'a') + "...'");

  // Empty segments match nothing.
  for (const char* path : {"/v1/sessions//act", "/v1/sessions/", "//healthz", "/healthz/"}) {
    CAPTURE(path);
    r = f.Send("GET", path);
    CHECK(r.status == 404);
    CHECK(Body(r)["error"]["code"] == "not_found");
  }
}

TEST_CASE("OPTIONS answers Allow and a method a route does not serve is 405 with Allow",
          "[http][router]") {
  Fixture f;
  HttpResponse r = f.Send("OPTIONS", "/v1/sessions/x/act");
  CHECK(r.status == 204);
  REQUIRE(r.headers.size() == 1);
  CHECK(r.headers[0] == std::pair<std::string, std::string>("Allow", "POST, OPTIONS"));
  r = f.Send("PUT", "/v1/sessions");
  CHECK(r.status == 405);
  CHECK(Body(r)["error"]["code"] == "method_not_allowed");
  CHECK(Body(r)["error"]["message"] == "PUT is not allowed on /v1/sessions; use GET, HEAD, POST");
  r = f.Send("HEAD", "/healthz");
  CHECK(r.status == 200);  // the connection drops the body
  r = f.Send("GET", "/nope?x=1");
  CHECK(Body(r)["error"]["message"] == "no route GET /nope");
}

TEST_CASE("bodies reach the Api and its errors are mapped once", "[http][router]") {
  Fixture f;
  HttpResponse r = f.Send("POST", "/v1/sessions", "{");
  CHECK(r.status == 400);
  CHECK(Body(r)["error"]["code"] == "invalid_json");
  r = f.Send("POST", "/v1/sessions", R"({"dt": 0.1})");
  CHECK(r.status == 400);
  CHECK(Body(r)["error"]["code"] == "invalid_argument");
  const std::string id = Body(f.Send("POST", "/v1/sessions", kConfig))["id"];
  r = f.Send("GET", "/v1/sessions/" + id + "/model");
  CHECK(r.status == 409);
  CHECK(Body(r)["error"]["code"] == "not_ready");
  // The query reaches the handler through the request, decoded.
  r = f.Send("GET", "/v1/sessions/" + id + "/transitions?limit=%32");
  CHECK(r.status == 200);
  r = f.Send("GET", "/v1/sessions/" + id + "/transitions?lim%69t=0");
  CHECK(r.status == 400);
  CHECK(Body(r)["error"]["message"].get<std::string>().find("limit must be") != std::string::npos);
  r = f.Send("GET", "/metrics");
  CHECK(r.status == 200);
  CHECK(r.content_type.rfind("text/plain", 0) == 0);
  CHECK(r.body.find("sindyrld_sessions 1") != std::string::npos);
}

TEST_CASE("the gate authenticates first and refuses compressed and multipart bodies",
          "[http][router]") {
  auto auth = std::make_shared<const sindyrl::Authenticator>(
      sindyrl::Authenticator::Parse("alice-token-0123456789 alice\n", "tokens"));
  sindyrl::Metrics metrics;
  const sindyrl::RequestGate gate = sindyrl::MakeRequestGate(auth, &metrics);
  HttpRequest r = Parse("POST", "/v1/sessions", "{}");
  r.tenant.clear();
  r.headers.emplace_back("content-encoding", "gzip");
  std::optional<HttpResponse> refusal = gate.Check(r);
  REQUIRE(refusal);
  CHECK(refusal->status == 401);  // before the encoding is looked at
  CHECK(refusal->close);
  r.headers.emplace_back("authorization", "Bearer alice-token-0123456789");
  refusal = gate.Check(r);
  REQUIRE(refusal);
  CHECK(refusal->status == 415);
  CHECK(r.tenant == "alice");
  r.headers.emplace_back("authorization", "Bearer alice-token-0123456789");
  refusal = gate.Check(r);
  REQUIRE(refusal);
  CHECK(refusal->status == 401);
  CHECK(Body(*refusal)["error"]["message"] ==
        "the request carries more than one Authorization header; send one");
  HttpRequest health = Parse("GET", "/healthz");
  health.tenant.clear();
  CHECK(!gate.Check(health));
  HttpRequest form = Parse("POST", "/v1/sessions", "{}");
  form.headers.emplace_back("authorization", "Bearer alice-token-0123456789");
  form.headers.emplace_back("content-type", "Multipart/Form-Data; boundary=x");
  refusal = gate.Check(form);
  REQUIRE(refusal);
  CHECK(refusal->status == 415);
  const sindyrl::RequestGate open = sindyrl::MakeRequestGate(nullptr, nullptr);
  HttpRequest anon = Parse("GET", "/v1/sessions");
  anon.tenant.clear();
  CHECK(!open.Check(anon));
  CHECK(anon.tenant == sindyrl::kAnonymousTenant);
}

TEST_CASE("every route checks its query parameters once, before its handler", "[http][router]") {
  Fixture f;
  const HttpResponse created = f.Send("POST", "/v1/sessions", kConfig);
  REQUIRE(created.status == 201);
  const std::string id = Body(created)["id"];
  CHECK(f.router.route_count() == 20);  // a new route is swept too
  int declared = 0;
  for (int route = 0; route < f.router.route_count(); ++route) {
    std::string path = f.router.RouteName(route);
    if (const size_t at = path.find("{id}"); at != std::string::npos) {
      path.replace(at, 4, path.rfind("/ui/assets/", 0) == 0 ? "app.mjs" : id);
    }
    for (const std::string method : {"GET", "POST", "DELETE"}) {
      if (!f.router.Serves(route, method)) continue;
      CAPTURE(path, method);
      const auto refused = [&](const std::string& query, const std::string& message) {
        const HttpResponse r = f.Send(method, path + "?" + query);
        CAPTURE(query, r.body);
        CHECK(r.status == 400);
        CHECK(Body(r)["error"]["code"] == "invalid_argument");
        CHECK(Body(r)["error"]["message"].get<std::string>().rfind(message, 0) == 0);
      };
      refused("zz=1", "'zz' is not a query parameter of this endpoint (it takes ");
      refused("zz", "'zz' is not a query parameter of this endpoint (it takes ");
      for (const sindyrl::QueryParam& p : f.router.QueryParams(route, method)) {
        ++declared;
        const bool integer = p.kind == sindyrl::QueryParam::Kind::kInteger;
        const bool choice = p.kind == sindyrl::QueryParam::Kind::kChoice;
        const std::string ok = integer ? std::to_string(p.lo) : choice ? p.choices.at(0) : "true";
        refused(p.name + "=" + ok + "&" + p.name + "=" + ok, p.name + " is given more than once");
        refused(p.name + "=oops", p.name + " must be ");
        refused(p.name + "=", p.name + " must be ");
        if (integer) refused(p.name + "=" + std::to_string(p.hi + 1), p.name + " must be ");
        // Accepted: a 400 now is the handler's (GET .../policy of this mbrl session), not the
        // parameter's.
        const HttpResponse accepted = f.Send(method, path + "?" + p.name + "=" + ok);
        CAPTURE(accepted.body);
        if (accepted.status == 400) {
          CHECK(Body(accepted)["error"]["message"].get<std::string>().find(p.name) ==
                std::string::npos);
        }
      }
    }
  }
  CHECK(declared == 5);  // start, limit, members, lang, weights
  // Nothing ran: the session is still there (DELETE was refused too) and empty.
  const HttpResponse session = f.Send("GET", "/v1/sessions/" + id);
  REQUIRE(session.status == 200);
  CHECK(Body(session)["buffer_size"] == 0);
}
