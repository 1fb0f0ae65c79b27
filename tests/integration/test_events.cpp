// GET /v1/sessions/{id}/events on a real daemon, read as a browser would over a raw socket
// (chunked SSE): tenants and 404s, the order of transitions and refit events, a refit event
// after POST .../refit, the end on DELETE, Last-Event-ID (also across a restart with
// --data-dir), keep-alive comments, the caps, and SIGTERM with streams open.

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <fstream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

using Clock = std::chrono::steady_clock;

const std::string kAlice = "alice-token-0123456789abcdef";
const std::string kBob = "bob-token-fedcba9876543210xyz";

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

httplib::Headers Bearer(const std::string& token) { return {{"Authorization", "Bearer " + token}}; }

struct TokenFile {
  TokenFile() : dir(MakeTempDir()), path(dir + "/tokens") {
    std::ofstream(path) << kAlice << " alice\n" << kBob << " bob\n";
  }
  ~TokenFile() { RemoveDir(dir); }
  std::string dir, path;
};

struct Event {
  std::string id, type, data;
  json body() const { return json::parse(data); }
};

// One GET .../events over its own socket: the status and head, then the chunked body decoded
// and parsed into events as they arrive.
class EventReader {
 public:
  EventReader(int port, const std::string& path, const std::vector<std::string>& headers = {}) {
    fd_ = ConnectLoopback(port);
    std::string request = "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n";
    for (const std::string& h : headers) request += h + "\r\n";
    request += "Accept: text/event-stream\r\n\r\n";
    REQUIRE(send(fd_, request.data(), request.size(), MSG_NOSIGNAL) ==
            static_cast<ssize_t>(request.size()));
    // The head.
    while (raw_.find("\r\n\r\n") == std::string::npos) {
      if (!Fill(10.0)) break;
    }
    const size_t end = raw_.find("\r\n\r\n");
    REQUIRE(end != std::string::npos);
    head_ = raw_.substr(0, end + 2);
    raw_.erase(0, end + 4);
    status_ = std::stoi(head_.substr(9, 3));
    chunked_ = head_.find("Transfer-Encoding: chunked") != std::string::npos;
    if (chunked_) {
      Decode();  // what came with the head
    } else {
      // An error answer: its body by Content-Length.
      const size_t cl = head_.find("Content-Length: ");
      const size_t n = cl == std::string::npos ? 0 : std::stoul(head_.substr(cl + 16));
      while (raw_.size() < n && Fill(10.0)) {
      }
      error_body_ = raw_.substr(0, n);
    }
  }
  ~EventReader() { Close(); }

  void Close() {
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
  }

  int status() const { return status_; }
  const std::string& head() const { return head_; }
  json error() const { return json::parse(error_body_); }
  bool ended() const { return last_chunk_; }
  const std::string& comments() const { return comments_; }

  // The next event within `timeout_s`; nullopt when none came (or the stream ended).
  std::optional<Event> Next(double timeout_s = 10.0) {
    const auto start = Clock::now();
    while (true) {
      if (std::optional<Event> e = Parse()) return e;
      const double left = timeout_s - std::chrono::duration<double>(Clock::now() - start).count();
      if (left <= 0 || last_chunk_ || !Fill(left)) return std::nullopt;
    }
  }

  // Reads until the peer closes (within timeout_s); true when it did.
  bool WaitClosed(double timeout_s) {
    const auto start = Clock::now();
    while (std::chrono::duration<double>(Clock::now() - start).count() < timeout_s) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 20) <= 0) continue;
      char buf[4096];
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return true;
      raw_.append(buf, static_cast<size_t>(n));
      Decode();
    }
    return false;
  }

 private:
  bool Fill(double timeout_s) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(timeout_s * 1000)) <= 0) return false;
    char buf[4096];
    const ssize_t n = recv(fd_, buf, sizeof buf, 0);
    if (n <= 0) return false;
    raw_.append(buf, static_cast<size_t>(n));
    if (chunked_) Decode();
    return true;
  }

  // Moves whole chunks from raw_ to body_.
  void Decode() {
    while (true) {
      const size_t line = raw_.find("\r\n");
      if (line == std::string::npos) return;
      const size_t size = std::stoul(raw_.substr(0, line), nullptr, 16);
      if (raw_.size() < line + 2 + size + 2) return;
      REQUIRE(raw_.substr(line + 2 + size, 2) == "\r\n");
      if (size == 0) last_chunk_ = true;
      body_ += raw_.substr(line + 2, size);
      raw_.erase(0, line + 2 + size + 2);
    }
  }

  // One event from body_ (comments and retry recorded, not returned).
  std::optional<Event> Parse() {
    while (true) {
      const size_t end = body_.find("\n\n");
      if (end == std::string::npos) return std::nullopt;
      const std::string block = body_.substr(0, end);
      body_.erase(0, end + 2);
      Event e;
      bool any = false;
      size_t pos = 0;
      while (pos <= block.size()) {
        size_t nl = block.find('\n', pos);
        if (nl == std::string::npos) nl = block.size();
        const std::string l = block.substr(pos, nl - pos);
        pos = nl + 1;
        if (l.empty()) continue;
        if (l[0] == ':') {
          comments_ += l + "\n";
          continue;
        }
        const size_t colon = l.find(": ");
        const std::string field = l.substr(0, colon), value = l.substr(colon + 2);
        if (field == "id") e.id = value;
        if (field == "event") e.type = value, any = true;
        if (field == "data") e.data = value, any = true;
      }
      if (any) return e;
    }
  }

  int fd_ = -1;
  std::string raw_, body_, head_, error_body_, comments_;
  int status_ = 0;
  bool chunked_ = false;
  bool last_chunk_ = false;
};

std::string Token(const std::string& t) { return "Authorization: Bearer " + t; }

}  // namespace

TEST_CASE("events: a token when tokens are on; another tenant's session is a 404", "[events]") {
  TokenFile tokens;
  Daemon d({"--tokens", tokens.path});
  const Reply created = d.Send("POST", "/v1/sessions", LinearConfig().dump(), Bearer(kAlice));
  REQUIRE(created.status == 201);
  const std::string id = created.body["id"];

  EventReader anonymous(d.port(), S(id, "/events"));
  CHECK(anonymous.status() == 401);
  CHECK(anonymous.error()["error"]["code"] == "unauthorized");

  EventReader bob(d.port(), S(id, "/events"), {Token(kBob)});
  EventReader nobody(d.port(), S("0123456789abcdef", "/events"), {Token(kBob)});
  CHECK(bob.status() == 404);
  CHECK(nobody.status() == 404);
  CHECK(bob.error()["error"]["message"] == "no session '" + id + "'");
  CHECK(nobody.error()["error"]["code"] == "not_found");

  EventReader alice(d.port(), S(id, "/events"), {Token(kAlice)});
  CHECK(alice.status() == 200);
  CHECK(alice.head().find("Content-Type: text/event-stream\r\n") != std::string::npos);
  CHECK(alice.head().find("Cache-Control: no-store\r\n") != std::string::npos);
  const std::optional<Event> first = alice.Next();
  REQUIRE(first);
  CHECK(first->type == "transitions");
  CHECK(first->id == "0:0");
}

TEST_CASE("events: transitions and refits in order, a refit event after POST .../refit",
          "[events]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  EventReader r(d.port(), S(id, "/events"));
  REQUIRE(r.status() == 200);
  std::optional<Event> e = r.Next();
  REQUIRE(e);
  CHECK(e->id == "0:0");
  CHECK(e->body() == json{{"buffer_size", 0}, {"total_pushed", 0}, {"model_version", 0}});

  REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(40, 0.1, 1)).status == 200);
  e = r.Next();
  REQUIRE(e);
  CHECK(e->type == "transitions");
  CHECK(e->id == "40:0");
  CHECK(e->body()["buffer_size"] == 40);

  const Reply refit = d.Post(S(id, "/refit"), json::object());
  REQUIRE(refit.status == 200);
  e = r.Next();
  REQUIRE(e);
  CHECK(e->type == "refit");
  CHECK(e->id == "40:1");
  const json data = e->body();
  const json& fit = refit.body["model"]["fit"];
  CHECK(data["model_version"] == 1);
  CHECK(data["nonzero"] == fit["nonzero"]);
  CHECK(data["rmse"] == fit["rmse"]);
  CHECK(data["at_transition"] == 40);
  CHECK(data["refit_at"].is_string());

  // Many changes: ids, buffer sizes and versions never go back.
  for (int i = 0; i < 10; ++i) {
    REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(5, 0.1, 10 + i)).status == 200);
    if (i % 3 == 0) REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  }
  int64_t total = 40, version = 1;
  while (total < 90 || version < 5) {
    e = r.Next();
    REQUIRE(e);
    const json b = e->body();
    const size_t colon = e->id.find(':');
    const int64_t id_total = std::stoll(e->id.substr(0, colon));
    const int64_t id_version = std::stoll(e->id.substr(colon + 1));
    CHECK(id_total >= total);
    CHECK(id_version >= version);
    if (e->type == "transitions") {
      CHECK(b["total_pushed"].get<int64_t>() >= total);
      total = b["total_pushed"];
    } else {
      REQUIRE(e->type == "refit");
      CHECK(b["model_version"].get<int64_t>() > version);
      version = b["model_version"];
    }
    CHECK(id_total == total);
    CHECK(id_version == version);
  }
  CHECK(total == 90);
  CHECK(version == 5);
}

TEST_CASE("events: a dyna session sends a policy event per trained policy", "[events][dyna]") {
  Daemon d;
  json config = LinearConfig();
  config["agent"] = {{"kind", "dyna"},
                     {"policy",
                      {{"trainer", "gradient"},
                       {"hidden", {4}},
                       {"train", "sync"},
                       {"steps_per_fit", 200},
                       {"rollout", {{"length", 10}}},
                       {"gradient", {{"horizon", 5}, {"batch", 4}}},
                       {"sparse", {{"library", {{"polynomial_degree", 1}}}}}}}};
  const std::string id = d.CreateSession(config);
  EventReader r(d.port(), S(id, "/events"));
  REQUIRE(r.status() == 200);
  REQUIRE(r.Next());  // the transitions event of the empty buffer
  REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(40, 0.1, 1)).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  std::vector<Event> events;  // up to the policy event, which follows its model's refit
  while (events.empty() || events.back().type != "policy") {
    std::optional<Event> e = r.Next();
    REQUIRE(e);
    events.push_back(*e);
  }
  REQUIRE(events.size() >= 2);
  const Event& refit = events[events.size() - 2];
  const Event& policy = events.back();
  CHECK(refit.type == "refit");
  CHECK(policy.type == "policy");
  CHECK(policy.id == "40:1:1");  // the policy version too, so Last-Event-ID resumes it
  const json data = policy.body();
  CHECK(data["policy_version"] == 1);
  CHECK(data["model_version"] == 1);
  CHECK(data["trainer"] == "gradient");
  CHECK(data["surrogate_return"] == d.Get(S(id, "/policy")).body["training"]["surrogate_return"]);
  CHECK(data.contains("sparse_nonzero"));
  CHECK(data.contains("policy_return"));

  // Last-Event-ID resumes after the policy: at it, nothing; at the refit before it, the policy.
  EventReader at(d.port(), S(id, "/events"), {"Last-Event-ID: " + policy.id});
  REQUIRE(at.status() == 200);
  CHECK_FALSE(at.Next(0.5));
  EventReader behind(d.port(), S(id, "/events"), {"Last-Event-ID: 40:1"});
  const std::optional<Event> e = behind.Next();
  REQUIRE(e);
  CHECK(e->type == "policy");
  CHECK(e->id == "40:1:1");
}

TEST_CASE("events: an automatic refit comes after the transitions that caused it", "[events]") {
  Daemon d;
  json config = LinearConfig();
  config["refit"] = {{"every", 20}, {"window", 0}, {"min_samples", 20}};
  const std::string id = d.CreateSession(config);
  EventReader r(d.port(), S(id, "/events"));
  REQUIRE(r.Next());
  const Reply push = d.Post(S(id, "/transitions"), EulerTransitions(20, 0.1, 2));
  REQUIRE(push.body["refit"] == true);
  // Whether the stream looked between the store and the fit or after both, the ids say the
  // transitions came first.
  std::optional<Event> e = r.Next();
  REQUIRE(e);
  CHECK(e->type == "transitions");
  CHECK(e->id == "20:0");
  e = r.Next();
  REQUIRE(e);
  CHECK(e->type == "refit");
  CHECK(e->id == "20:1");
}

TEST_CASE("events: the stream ends with an end event when the session is deleted", "[events]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  EventReader r(d.port(), S(id, "/events"));
  REQUIRE(r.Next());
  REQUIRE(d.Delete(S(id)).status == 204);
  const std::optional<Event> e = r.Next();
  REQUIRE(e);
  CHECK(e->type == "end");
  CHECK(e->body()["reason"] == "deleted");
  CHECK(r.WaitClosed(5.0));
  CHECK(r.ended());  // the chunked body was ended properly, then the connection closed
  // And the session is gone for a new stream.
  EventReader again(d.port(), S(id, "/events"));
  CHECK(again.status() == 404);
}

TEST_CASE("events: Last-Event-ID resumes after the last event seen", "[events]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(30, 0.1, 3)).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  std::string last;
  {
    EventReader r(d.port(), S(id, "/events"));
    std::optional<Event> a = r.Next(), b = r.Next();
    REQUIRE(a);
    REQUIRE(b);
    CHECK(a->id == "30:0");
    CHECK(b->id == "30:1");
    last = b->id;
  }
  // Missed while away: more transitions and two refits. Back: one transitions event with the
  // latest counts, one refit event with the latest model.
  REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(7, 0.1, 4)).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  {
    EventReader r(d.port(), S(id, "/events"), {"Last-Event-ID: " + last});
    std::optional<Event> a = r.Next(), b = r.Next();
    REQUIRE(a);
    REQUIRE(b);
    CHECK(a->type == "transitions");
    CHECK(a->id == "37:1");
    CHECK(a->body()["total_pushed"] == 37);
    CHECK(b->type == "refit");
    CHECK(b->id == "37:3");
    CHECK(b->body()["model_version"] == 3);
    last = b->id;
  }
  {
    // Up to date: nothing until something changes.
    EventReader r(d.port(), S(id, "/events"), {"Last-Event-ID: " + last});
    CHECK_FALSE(r.Next(0.5));
    REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(1, 0.1, 5)).status == 200);
    const std::optional<Event> a = r.Next();
    REQUIRE(a);
    CHECK(a->id == "38:3");
  }
  EventReader bad(d.port(), S(id, "/events"), {"Last-Event-ID: 38"});
  CHECK(bad.status() == 400);
  CHECK(bad.error()["error"]["code"] == "invalid_argument");
  CHECK(bad.error()["error"]["message"].get<std::string>().find("Last-Event-ID") == 0);
}

TEST_CASE("events: ids survive a restart with --data-dir", "[events]") {
  const std::string dir = MakeTempDir();
  std::string id, last;
  {
    Daemon d({"--data-dir", dir});
    id = d.CreateSession(LinearConfig());
    REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(25, 0.1, 6)).status == 200);
    REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
    EventReader r(d.port(), S(id, "/events"));
    REQUIRE(r.Next());
    const std::optional<Event> b = r.Next();
    REQUIRE(b);
    last = b->id;
    CHECK(last == "25:1");
  }
  Daemon d({"--data-dir", dir});
  EventReader r(d.port(), S(id, "/events"), {"Last-Event-ID: " + last});
  REQUIRE(r.status() == 200);
  CHECK_FALSE(r.Next(0.5));  // nothing new, though the daemon is new
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  const std::optional<Event> e = r.Next();
  REQUIRE(e);
  CHECK(e->id == "25:2");
  RemoveDir(dir);
}

TEST_CASE("events: a quiet stream gets keep-alive comments", "[events]") {
  Daemon d({"--event-keep-alive", "0.2"});
  const std::string id = d.CreateSession(LinearConfig());
  EventReader r(d.port(), S(id, "/events"));
  REQUIRE(r.Next());
  CHECK_FALSE(r.Next(1.0));
  CHECK(r.comments().find(": keep-alive\n") != std::string::npos);
}

TEST_CASE("events: the caps per daemon and per tenant answer 429 naming the flag", "[events]") {
  TokenFile tokens;
  Daemon d(
      {"--tokens", tokens.path, "--max-event-streams", "3", "--max-event-streams-per-tenant", "2"});
  const std::string a =
      d.Send("POST", "/v1/sessions", LinearConfig().dump(), Bearer(kAlice)).body["id"];
  const std::string b =
      d.Send("POST", "/v1/sessions", LinearConfig().dump(), Bearer(kBob)).body["id"];
  auto a1 = std::make_unique<EventReader>(d.port(), S(a, "/events"), std::vector{Token(kAlice)});
  EventReader a2(d.port(), S(a, "/events"), {Token(kAlice)});
  REQUIRE(a1->status() == 200);
  REQUIRE(a2.status() == 200);
  EventReader a3(d.port(), S(a, "/events"), {Token(kAlice)});
  CHECK(a3.status() == 429);
  CHECK(a3.error()["error"]["code"] == "resource_exhausted");
  CHECK(a3.error()["error"]["message"].get<std::string>().find("--max-event-streams-per-tenant") !=
        std::string::npos);
  EventReader b1(d.port(), S(b, "/events"), {Token(kBob)});
  REQUIRE(b1.status() == 200);
  EventReader b2(d.port(), S(b, "/events"), {Token(kBob)});
  CHECK(b2.status() == 429);
  CHECK(b2.error()["error"]["message"].get<std::string>().find("(--max-event-streams)") !=
        std::string::npos);

  // A client that goes frees its stream (once the daemon notices, within a poll slice).
  a1.reset();
  const auto start = Clock::now();
  int status = 0;
  while (Clock::now() - start < std::chrono::seconds(10)) {
    EventReader again(d.port(), S(a, "/events"), {Token(kAlice)});
    status = again.status();
    if (status == 200) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  CHECK(status == 200);
  // The metrics count them.
  const Reply metrics = d.Send("GET", "/metrics", "", Bearer(kAlice));
  CHECK(metrics.text.find("sindyrld_event_streams_max 3\n") != std::string::npos);
}

TEST_CASE("events: SIGTERM stops the daemon promptly with streams open", "[events][faults]") {
  Daemon d;
  const std::string id = d.CreateSession(LinearConfig());
  std::vector<std::unique_ptr<EventReader>> readers;
  for (int i = 0; i < 5; ++i) {
    readers.push_back(std::make_unique<EventReader>(d.port(), S(id, "/events")));
    REQUIRE(readers.back()->Next());
  }
  // Each stream ends within a poll slice of the stop; a stream that kept its connection would
  // hold the daemon past the bound (-1).
  CHECK(d.process().Stop(SIGTERM, 10.0) == 0);
  for (auto& r : readers) CHECK(r->WaitClosed(2.0));
}
