// The transport: routes, methods, bodies and their limits, and the error shape.

#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

// Every error carries {"error": {"code", "message"}} and nothing else.
void CheckError(const Reply& r, int status, const std::string& code,
                const std::string& message_part = "") {
  INFO(r.text);
  CHECK(r.status == status);
  REQUIRE(r.body.is_object());
  CHECK(r.body.size() == 1);
  CHECK(r.Code() == code);
  CHECK(!r.Message().empty());
  if (!message_part.empty()) CHECK(r.Message().find(message_part) != std::string::npos);
}

std::string Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) {
    ++n;
  }
  return std::to_string(n);
}

}  // namespace

TEST_CASE("unknown routes and sessions are 404 not_found", "[http]") {
  Daemon d;
  CheckError(d.Get("/nope"), 404, "not_found", "GET /nope");
  CheckError(d.Get("/v1/sessions/abc/unknown"), 404, "not_found");
  CheckError(d.Post("/v2/sessions", json::object()), 404, "not_found");
  CheckError(d.Get("/v1/sessions/0123456789abcdef"), 404, "not_found",
             "no session '0123456789abcdef'");
  for (const char* path : {"/v1/sessions/x/model", "/v1/sessions/x/model/history"}) {
    CheckError(d.Get(path), 404, "not_found", "no session 'x'");
  }
  for (const char* path : {"/v1/sessions/x/transitions", "/v1/sessions/x/refit",
                           "/v1/sessions/x/act", "/v1/sessions/x/predict", "/v1/sessions/x/step"}) {
    CheckError(d.Post(path, json::object()), 404, "not_found", "no session 'x'");
  }
  CheckError(d.Delete("/v1/sessions/x"), 404, "not_found");
}

TEST_CASE("a known path with the wrong method is 405 with Allow", "[http]") {
  Daemon d;
  struct Case {
    const char* method;
    const char* path;
    const char* allow;
  };
  for (const Case& c :
       {Case{"POST", "/healthz", "GET, HEAD"}, Case{"DELETE", "/v1/sessions", "GET, HEAD, POST"},
        Case{"PUT", "/v1/sessions/abc", "GET, HEAD, DELETE"},
        Case{"GET", "/v1/sessions/abc/act", "POST"},
        Case{"PATCH", "/v1/sessions/abc/model", "GET, HEAD"}}) {
    CAPTURE(c.method, c.path);
    const Reply r = d.Send(c.method, c.path, "{}");
    CheckError(r, 405, "method_not_allowed", c.method);
    CHECK(r.Header("Allow") == c.allow);
  }
  const Reply head = d.Send("HEAD", "/healthz");
  CHECK(head.status == 200);
  CHECK(head.text.empty());
  const Reply options = d.Send("OPTIONS", "/v1/sessions");
  CHECK(options.status == 204);
  CHECK(options.Header("Allow") == "GET, HEAD, POST, OPTIONS");
}

TEST_CASE("bodies that are not JSON are 400 invalid_json", "[http]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  for (const char* text : {"{", "{\"x\": [1, 2", "nul", "x=1&y=2", "{'x': 1}", "{\"x\": 01}"}) {
    CAPTURE(text);
    CheckError(d.PostText("/v1/sessions/" + id + "/act", text), 400, "invalid_json",
               "not valid JSON");
  }
  // An empty body is {} only where the contract allows {} (refit).
  CheckError(d.PostText("/v1/sessions/" + id + "/act", ""), 400, "invalid_json", "empty");
  CheckError(d.PostText("/v1/sessions", ""), 400, "invalid_json", "empty");
  CheckError(d.PostText("/v1/sessions/" + id + "/refit", ""), 409, "not_ready");
  // Deep nesting is refused before it costs anything.
  const std::string deep = std::string(10000, '[') + std::string(10000, ']');
  CheckError(d.PostText("/v1/sessions", deep), 400, "invalid_json", "nests deeper");
  // JSON that is not an object is a bad argument, not bad JSON.
  CheckError(d.PostText("/v1/sessions", "[1, 2]"), 400, "invalid_argument",
             "the body must be an object");
}

TEST_CASE("NaN and Infinity and out-of-range literals are 400 invalid_argument naming the field",
          "[http]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  const std::string act = "/v1/sessions/" + id + "/act";
  CheckError(d.PostText(act, R"({"x": [NaN, 0]})"), 400, "invalid_argument", "x[0] is NaN");
  CheckError(d.PostText(act, R"({"x": [0, 1], "t": Infinity})"), 400, "invalid_argument",
             "t is Infinity");
  CheckError(d.PostText(act, R"({"x": [0, -Infinity]})"), 400, "invalid_argument",
             "x[1] is -Infinity");
  CheckError(d.PostText(act, R"({"x": [0, 1e400]})"), 400, "invalid_argument",
             "x[1] is out of range");
  CheckError(d.PostText("/v1/sessions/" + id + "/transitions",
                        R"({"transitions": [{"x": [0, 0], "u": [0], "x_next": [0, 0]},
                                     {"x": [0, 0], "u": [-1e999], "x_next": [0, 0]}]})"),
             400, "invalid_argument", "transitions[1].u[0] is out of range");
  CheckError(d.PostText("/v1/sessions", R"({"dt": NaN})"), 400, "invalid_argument", "dt is NaN");
  CHECK(d.Get("/v1/sessions/" + id).body["buffer_size"] == 0);
}

TEST_CASE("bodies over --max-body-bytes are 413 payload_too_large", "[http]") {
  Daemon d({"--max-body-bytes", "2048"});
  const std::string id = d.CreateSession(LinearConfig());
  const json small = EulerTransitions(5, 0.1, 1);
  REQUIRE(small.dump().size() < 2048);
  CHECK(d.Post("/v1/sessions/" + id + "/transitions", small).status == 200);
  const json big = EulerTransitions(40, 0.1, 2);
  REQUIRE(big.dump().size() > 2048);
  CheckError(d.Post("/v1/sessions/" + id + "/transitions", big), 413, "payload_too_large",
             "at most 2048");
  CHECK(d.Get("/v1/sessions/" + id).body["buffer_size"] == 5);
}

TEST_CASE("chunked and compressed request bodies are refused before they are read", "[http]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  const std::string path = "/v1/sessions/" + id + "/transitions";
  const std::string body = EulerTransitions(3, 0.1, 1).dump();
  {
    // A chunked body (raw: the answer comes before the body is read, so an HTTP client that
    // is still sending may see the connection close first).
    char size[32];
    std::snprintf(size, sizeof size, "%zx", body.size());
    const std::string answer =
        RawExchange(d.port(), "POST " + path +
                                  " HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                                  "Transfer-Encoding: chunked\r\n\r\n" +
                                  size + "\r\n" + body + "\r\n0\r\n\r\n");
    INFO(answer);
    CHECK(answer.rfind("HTTP/1.1 411", 0) == 0);
    CHECK(answer.find("\"length_required\"") != std::string::npos);
    CHECK(Count(answer, "HTTP/1.1 ") == "1");
  }
  {
    httplib::Client cli("127.0.0.1", d.port());
    cli.set_tcp_nodelay(true);
    cli.set_compress(true);  // a real gzip body with Content-Encoding: gzip
    auto res = cli.Post(path, body, "application/json");
    REQUIRE(res);
    CHECK(res->status == 415);
    CHECK(json::parse(res->body)["error"]["code"] == "unsupported_media_type");
  }
  CheckError(d.Send("POST", path, body, {{"Content-Encoding", "br"}}), 415,
             "unsupported_media_type", "Content-Encoding 'br'");
  CHECK(d.Get("/v1/sessions/" + id).body["buffer_size"] == 0);
  CHECK(d.Post(path, json::parse(body)).status == 200);
}

TEST_CASE("a refused body is not read as the next request", "[http]") {
  Daemon d;
  // The unread body is itself a request; the connection must close after the refusal.
  const std::string inner = "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
  const std::string request =
      "POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Encoding: gzip\r\n"
      "Content-Length: " +
      std::to_string(inner.size()) + "\r\n\r\n" + inner;
  const std::string answer = RawExchange(d.port(), request);
  INFO(answer);
  CHECK(answer.rfind("HTTP/1.1 415", 0) == 0);
  CHECK(Count(answer, "HTTP/1.1 ") == "1");
}

TEST_CASE("a POST without Content-Length has an empty body and is answered at once", "[http]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  const auto start = std::chrono::steady_clock::now();
  const std::string answer =
      RawExchange(d.port(), "POST /v1/sessions/" + id +
                                "/refit HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
  INFO(answer);
  CHECK(answer.rfind("HTTP/1.1 409", 0) == 0);  // {} accepted; no data yet
  CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < 1.0);
}

TEST_CASE("any Content-Type whose body is JSON is accepted (curl -d sends form encoding)",
          "[http]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  // Over httplib's 8 KiB limit for form bodies.
  const std::string body = EulerTransitions(100, 0.1, 4).dump();
  REQUIRE(body.size() > 8192);
  const Reply r =
      d.PostText("/v1/sessions/" + id + "/transitions", body, "application/x-www-form-urlencoded");
  INFO(r.text);
  CHECK(r.status == 200);
  CHECK(r.body["accepted"] == 100);
  CHECK(d.PostText("/v1/sessions/" + id + "/act", R"({"x": [0, 0]})", "text/plain").status == 200);
}

TEST_CASE("malformed HTTP gets a JSON error and the daemon keeps serving", "[http]") {
  Daemon d;
  // Framing errors are the contract's bad_request, with a message saying what was wrong.
  const std::string answer = RawExchange(d.port(), "FOO / HTTP/1.1\r\nHost: x\r\n\r\n");
  INFO(answer);
  CHECK(answer.rfind("HTTP/1.1 400", 0) == 0);
  CHECK(answer.find("\"bad_request\"") != std::string::npos);
  CHECK(answer.find("the method 'FOO' is not one this daemon serves") != std::string::npos);
  const std::string bad_length =
      RawExchange(d.port(), "POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n");
  INFO(bad_length);
  CHECK(bad_length.rfind("HTTP/1.1 400", 0) == 0);
  CHECK(bad_length.find("Content-Length 'abc' is not a byte count") != std::string::npos);
  CHECK(d.Get("/healthz").status == 200);
}
