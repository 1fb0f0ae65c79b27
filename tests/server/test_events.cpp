// The event streams (server/events/): SSE framing and ids, the frames between two states of a
// real session, the stream loop on a sink that records what it is given (a slow one too), the
// caps, and the routes through the real router (events, the page's files, the gate).

#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "app/request_gate.hpp"
#include "app/router.hpp"
#include "codec/request_codec.hpp"
#include "codec/session_config_codec.hpp"
#include "events/event_streams.hpp"
#include "events/sse.hpp"
#include "http/request_parser.hpp"
#include "ui/ui_assets.hpp"

using nlohmann::json;
using sindyrl::ActivityState;
using sindyrl::EventId;
using sindyrl::HttpRequest;
using sindyrl::HttpResponse;
using sindyrl::Session;

namespace {

using Clock = std::chrono::steady_clock;

const char* kConfig = R"({"state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
  "action_bounds": {"low": [-1], "high": [1]},
  "model": {"library": {"polynomial_degree": 1}},
  "refit": {"every": 0, "window": 0, "min_samples": 0},
  "planner": {"horizon": 5, "population": 16},
  "cost": {"terms": [{"state": "p"}]}})";

std::shared_ptr<Session> NewSession(const std::string& id = "s") {
  return std::make_shared<Session>(
      id, sindyrl::ParseSessionConfig(json::parse(kConfig), sindyrl::ConfigSource::kRequest), 0.0);
}

// The same system as a dyna session, its policy trained in the publishing call (set in C++:
// the events read the session, however its configuration was made).
std::shared_ptr<Session> NewDynaSession() {
  sindyrl::SessionConfig c =
      sindyrl::ParseSessionConfig(json::parse(kConfig), sindyrl::ConfigSource::kRequest);
  c.agent.kind = sindyrl::AgentKind::kDyna;
  sindyrl::DynaOptions& d = c.agent.dyna;
  d.train = sindyrl::DynaOptions::Train::kSync;
  d.steps_per_fit = 100;
  d.trainer.kind = sindyrl::PolicyTrainerOptions::Kind::kGradient;
  d.trainer.policy.hidden = {8};
  d.trainer.rollout_length = 10;
  d.trainer.gradient.horizon = 10;
  d.trainer.gradient.batch = 8;
  d.sparse.samples = 200;
  d.sparse.library.polynomial_degree = 1;
  return std::make_shared<Session>("d", c, 0.0);
}

json Transitions(int n, int offset = 0) {
  json list = json::array();
  for (int i = offset; i < offset + n; ++i) {
    const double p = std::sin(0.7 * i), v = std::cos(1.3 * i), u = std::sin(0.31 * i + 1);
    list.push_back({{"x", {p, v}}, {"u", {u}}, {"x_next", {p + 0.1 * v, v + 0.1 * u}}});
  }
  return {{"transitions", list}};
}

void Push(Session& s, int n, int offset = 0) {
  const sindyrl::TransitionsRequest req =
      sindyrl::ParseTransitionsRequest(Transitions(n, offset), s.config());
  s.AddTransitions(req.batch, req.has_t);
}

struct Frame {
  std::string id, event, data;
};

// The events in SSE text, as a reader parses them (comments and retry skipped).
std::vector<Frame> Frames(const std::string& text) {
  std::vector<Frame> out;
  Frame f;
  bool any = false;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    if (line.empty()) {
      if (any) out.push_back(f);
      f = Frame{};
      any = false;
      continue;
    }
    if (line[0] == ':') continue;
    const size_t colon = line.find(':');
    const std::string field = line.substr(0, colon);
    std::string value = colon == std::string::npos ? "" : line.substr(colon + 1);
    if (!value.empty() && value[0] == ' ') value.erase(0, 1);
    if (field == "id") f.id = value, any = true;
    if (field == "event") f.event = value, any = true;
    if (field == "data") f.data += (f.data.empty() ? "" : "\n") + value, any = true;
  }
  return out;
}

// A StreamSink that keeps what it is given; it can be closed, and made to block in Write until
// released (a client that reads nothing).
class RecordingSink : public sindyrl::StreamSink {
 public:
  bool Write(std::string_view data) override {
    std::unique_lock lock(mu_);
    ++writes_;
    cv_.notify_all();
    cv_.wait(lock, [&] { return !blocked_ || !open_; });
    if (!open_) return false;
    text_.append(data);
    cv_.notify_all();
    return true;
  }
  bool Open() override {
    std::lock_guard lock(mu_);
    return open_;
  }
  void Close() {
    std::lock_guard lock(mu_);
    open_ = false;
    cv_.notify_all();
  }
  void Block(bool b) {
    std::lock_guard lock(mu_);
    blocked_ = b;
    cv_.notify_all();
  }
  std::string text() {
    std::lock_guard lock(mu_);
    return text_;
  }
  int writes() {
    std::lock_guard lock(mu_);
    return writes_;
  }
  // Waits (up to 10 s) until `pred(text)` holds; false on the timeout.
  template <typename P>
  bool WaitFor(P pred) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(10), [&] { return pred(text_); });
  }
  bool WaitForWrites(int n) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(10), [&] { return writes_ >= n; });
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::string text_;
  bool open_ = true;
  bool blocked_ = false;
  int writes_ = 0;
};

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) ++n;
  return n;
}

sindyrl::EventStreamOptions Fast() {
  sindyrl::EventStreamOptions o;
  o.min_interval = 0.01;
  o.keep_alive = 60;
  return o;
}

}  // namespace

TEST_CASE("sse: an event's fields, one data line per line of data", "[events][sse]") {
  CHECK(sindyrl::SseEvent("1:2", "refit", R"({"a":1})") ==
        "id: 1:2\nevent: refit\ndata: {\"a\":1}\n\n");
  CHECK(sindyrl::SseEvent("", "end", "x") == "event: end\ndata: x\n\n");
  CHECK(sindyrl::SseEvent("", "", "") == "data: \n\n");
  // LF, CRLF and CR all end a line for a reader: each becomes a data field.
  CHECK(sindyrl::SseEvent("", "", "a\nb\r\nc\rd") == "data: a\ndata: b\ndata: c\ndata: d\n\n");
  CHECK(sindyrl::SseComment("keep-alive") == ": keep-alive\n\n");
  CHECK(sindyrl::SseComment("a\nb") == ": a b\n\n");
  CHECK(sindyrl::SseRetry(3000) == "retry: 3000\n\n");
  const std::vector<Frame> f = Frames(sindyrl::SseEvent("7:1", "x", "a\nb"));
  REQUIRE(f.size() == 1);
  CHECK(f[0].data == "a\nb");
}

TEST_CASE("sse: event ids are TOTAL:VERSION[:POLICY] and nothing else", "[events][sse]") {
  CHECK(sindyrl::FormatEventId({1200, 14}) == "1200:14");
  CHECK(sindyrl::ParseEventId("1200:14") == EventId{1200, 14});
  CHECK(sindyrl::ParseEventId("0:0") == EventId{0, 0});
  // A dyna session's, once it has a policy.
  CHECK(sindyrl::FormatEventId({1200, 14, 3}) == "1200:14:3");
  CHECK(sindyrl::ParseEventId("1200:14:3") == EventId{1200, 14, 3});
  for (const char* bad :
       {"", ":", "1:", ":1", "1", "1:2:", "1:2:3:4", "1::3", "1:2:-3", "-1:2", "+1:2", " 1:2",
        "1:2 ", "1.0:2", "0x1:2", "1234567890123456789:1", "a:b"}) {
    INFO(bad);
    CHECK_FALSE(sindyrl::ParseEventId(bad));
  }
}

TEST_CASE("events: the frames from a reader's state to the session's", "[events]") {
  auto s = NewSession();
  EventId next;

  // A reader that has seen nothing gets the state: transitions, and refit once there is a model.
  std::vector<Frame> f =
      Frames(sindyrl::EventFrames(std::nullopt, s->activity().Latest(), *s, &next));
  REQUIRE(f.size() == 1);
  CHECK(f[0].event == "transitions");
  CHECK(f[0].id == "0:0");
  CHECK(json::parse(f[0].data) ==
        json{{"buffer_size", 0}, {"total_pushed", 0}, {"model_version", 0}});
  CHECK(next == EventId{0, 0});

  Push(*s, 12);
  s->Refit();
  f = Frames(sindyrl::EventFrames(std::nullopt, s->activity().Latest(), *s, &next));
  REQUIRE(f.size() == 2);
  CHECK(f[0].event == "transitions");
  CHECK(f[0].id == "12:0");  // the version the reader has seen, until the refit frame
  CHECK(json::parse(f[0].data)["model_version"] == 1);
  CHECK(f[1].event == "refit");
  CHECK(f[1].id == "12:1");
  const json refit = json::parse(f[1].data);
  CHECK(refit["model_version"] == 1);
  CHECK(refit["nonzero"].is_number_integer());
  CHECK(refit["rmse"].size() == 2);
  CHECK(refit["at_transition"] == 12);
  CHECK(refit["samples"] == 12);
  CHECK(refit["refit_at"].is_string());
  CHECK(next == EventId{12, 1});

  // Up to date: nothing.
  CHECK(sindyrl::EventFrames(next, s->activity().Latest(), *s, &next).empty());
  // Only the model changed: only refit.
  s->Refit();
  f = Frames(sindyrl::EventFrames(next, s->activity().Latest(), *s, &next));
  REQUIRE(f.size() == 1);
  CHECK(f[0].event == "refit");
  CHECK(f[0].id == "12:2");
  // Only transitions.
  Push(*s, 3, 12);
  f = Frames(sindyrl::EventFrames(next, s->activity().Latest(), *s, &next));
  REQUIRE(f.size() == 1);
  CHECK(f[0].event == "transitions");
  CHECK(f[0].id == "15:2");
  // Closed: the end event, without an id (a reader keeps its last one).
  s->activity().Close();
  f = Frames(sindyrl::EventFrames(next, s->activity().Latest(), *s, &next));
  REQUIRE(f.size() == 1);
  CHECK(f[0].event == "end");
  CHECK(f[0].id.empty());
  CHECK(json::parse(f[0].data)["reason"] == "deleted");
}

TEST_CASE("events: a dyna session's trained policy, after the refit it was trained in",
          "[events][dyna]") {
  auto s = NewDynaSession();
  EventId next;
  Push(*s, 12);
  s->Refit();
  std::vector<Frame> f =
      Frames(sindyrl::EventFrames(std::nullopt, s->activity().Latest(), *s, &next));
  REQUIRE(f.size() == 3);
  CHECK(f[0].event == "transitions");
  CHECK(f[0].id == "12:0");
  CHECK(f[1].event == "refit");
  CHECK(f[1].id == "12:1");
  CHECK(f[2].event == "policy");
  CHECK(f[2].id == "12:1:1");
  const json policy = json::parse(f[2].data);
  CHECK(policy["policy_version"] == 1);
  CHECK(policy["model_version"] == 1);
  CHECK(policy["trainer"] == "gradient");
  CHECK((policy["surrogate_return"].is_number() || policy["surrogate_return"].is_null()));
  CHECK((policy["sparse_nonzero"].is_number_integer() || policy["sparse_nonzero"].is_null()));
  CHECK(next == EventId{12, 1, 1});
  CHECK(sindyrl::EventFrames(next, s->activity().Latest(), *s, &next).empty());

  // The next refit trains again: refit then policy; a reader at the refit gets only the policy.
  s->Refit();
  f = Frames(sindyrl::EventFrames(next, s->activity().Latest(), *s, &next));
  REQUIRE(f.size() == 2);
  CHECK(f[0].id == "12:2:1");
  CHECK(f[1].event == "policy");
  CHECK(f[1].id == "12:2:2");
  f = Frames(sindyrl::EventFrames(EventId{12, 2, 1}, s->activity().Latest(), *s, &next));
  REQUIRE(f.size() == 1);
  CHECK(f[0].event == "policy");
  CHECK(json::parse(f[0].data)["policy_version"] == 2);
  // A session without a policy keeps two-part ids (above); pushes keep the policy's version.
  Push(*s, 2, 12);
  f = Frames(sindyrl::EventFrames(next, s->activity().Latest(), *s, &next));
  REQUIRE(f.size() == 1);
  CHECK(f[0].event == "transitions");
  CHECK(f[0].id == "14:2:2");
}

TEST_CASE("events: a stream sends changes in order and ends when the session closes", "[events]") {
  auto s = NewSession();
  RecordingSink sink;
  std::thread producer([&] { sindyrl::RunEventStream(sink, s, std::nullopt, Fast()); });
  REQUIRE(sink.WaitFor([](const std::string& t) { return Count(t, "event: transitions") == 1; }));
  CHECK(sink.text().rfind("retry: 3000\n\n", 0) == 0);

  Push(*s, 12);
  REQUIRE(sink.WaitFor([](const std::string& t) { return t.find("id: 12:0") != t.npos; }));
  s->Refit();
  REQUIRE(sink.WaitFor([](const std::string& t) { return t.find("event: refit") != t.npos; }));
  s->activity().Close();
  producer.join();  // returns by itself once closed

  const std::vector<Frame> f = Frames(sink.text());
  REQUIRE(f.size() == 4);
  CHECK(f[0].id == "0:0");
  CHECK(f[1].id == "12:0");
  CHECK(f[2].id == "12:1");
  CHECK(f[2].event == "refit");
  CHECK(f[3].event == "end");
}

TEST_CASE("events: a stream resumes after Last-Event-ID", "[events]") {
  auto s = NewSession();
  Push(*s, 12);
  s->Refit();
  Push(*s, 4, 12);
  {
    // At the current state: nothing until the next change.
    RecordingSink sink;
    std::thread producer([&] { sindyrl::RunEventStream(sink, s, EventId{16, 1}, Fast()); });
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    CHECK(Frames(sink.text()).empty());
    Push(*s, 1, 16);
    REQUIRE(sink.WaitFor([](const std::string& t) { return t.find("id: 17:1") != t.npos; }));
    sink.Close();
    producer.join();
    CHECK(Frames(sink.text()).size() == 1);
  }
  {
    // Behind on the transitions only: one transitions frame, no refit.
    RecordingSink sink;
    std::thread producer([&] { sindyrl::RunEventStream(sink, s, EventId{12, 1}, Fast()); });
    REQUIRE(sink.WaitFor([](const std::string& t) { return t.find("id: 17:1") != t.npos; }));
    sink.Close();
    producer.join();
    const std::vector<Frame> f = Frames(sink.text());
    REQUIRE(f.size() == 1);
    CHECK(f[0].event == "transitions");
  }
}

TEST_CASE("events: a reader that reads nothing never holds up the session", "[events]") {
  auto s = NewSession();
  RecordingSink sink;
  std::thread producer([&] { sindyrl::RunEventStream(sink, s, std::nullopt, Fast()); });
  REQUIRE(sink.WaitFor([](const std::string& t) { return t.find("id: 0:0") != t.npos; }));

  sink.Block(true);
  Push(*s, 1);
  REQUIRE(sink.WaitForWrites(3));  // the producer is stuck in Write
  // Meanwhile pushes and fits go on as if nobody watched (a hang here fails by timeout).
  for (int i = 0; i < 50; ++i) Push(*s, 2, 1 + 2 * i);
  s->Refit();
  s->Refit();
  CHECK(s->activity().Latest().total_pushed == 101);

  // Released: the frame it was writing, then the latest state in one round, not 52 frames.
  sink.Block(false);
  REQUIRE(sink.WaitFor([](const std::string& t) { return t.find("id: 101:2") != t.npos; }));
  sink.Close();
  producer.join();
  const std::vector<Frame> f = Frames(sink.text());
  REQUIRE(f.size() == 4);
  CHECK(f[1].id == "1:0");
  CHECK(f[2].id == "101:0");
  CHECK(json::parse(f[2].data)["total_pushed"] == 101);
  CHECK(f[3].id == "101:2");
  CHECK(f[3].event == "refit");
}

TEST_CASE("events: a quiet stream sends keep-alive comments, and stops when the client goes",
          "[events]") {
  auto s = NewSession();
  RecordingSink sink;
  sindyrl::EventStreamOptions o = Fast();
  o.keep_alive = 0.05;
  std::thread producer([&] { sindyrl::RunEventStream(sink, s, std::nullopt, o); });
  REQUIRE(sink.WaitFor([](const std::string& t) { return Count(t, ": keep-alive\n\n") >= 3; }));
  const Clock::time_point closed = Clock::now();
  sink.Close();
  producer.join();
  // Within a poll slice or so (not asserted tightly: timings here are noise).
  CHECK(Clock::now() - closed < std::chrono::seconds(5));
}

TEST_CASE("events: the caps per daemon and per tenant, released with the answer", "[events]") {
  auto a = NewSession("a");
  auto b = NewSession("b");
  sindyrl::EventStreamOptions o = Fast();
  o.max_streams = 3;
  o.max_streams_per_tenant = 2;
  sindyrl::EventStreams streams(
      [&](const std::string& tenant, const std::string& id) -> std::shared_ptr<Session> {
        if (tenant == "alice" && id == "a") return a;
        if (tenant == "bob" && id == "b") return b;
        throw sindyrl::Error(sindyrl::ErrorCode::kNotFound, "no session '" + id + "'");
      },
      o);
  const auto code = [&](const std::string& tenant, const std::string& id,
                        std::optional<std::string> last = std::nullopt) {
    try {
      streams.Open(tenant, id, last);
    } catch (const sindyrl::Error& e) {
      return std::string(sindyrl::ErrorCodeName(e.code())) + ": " + e.what();
    }
    return std::string("ok");
  };
  CHECK(code("alice", "b").rfind("not_found", 0) == 0);
  CHECK(code("alice", "a", "12").find("Last-Event-ID '12' is not an id") != std::string::npos);
  CHECK(streams.open() == 0);  // refusals hold nothing

  std::vector<HttpResponse> held;
  held.push_back(streams.Open("alice", "a", std::nullopt));
  held.push_back(streams.Open("alice", "a", "0:0"));
  CHECK(held[0].content_type == "text/event-stream");
  CHECK(held[0].stream);
  CHECK(streams.open() == 2);
  CHECK(streams.open("alice") == 2);
  CHECK(code("alice", "a").find("--max-event-streams-per-tenant") != std::string::npos);
  held.push_back(streams.Open("bob", "b", std::nullopt));
  CHECK(code("bob", "b").find("--max-event-streams)") != std::string::npos);
  CHECK(code("bob", "b").rfind("resource_exhausted", 0) == 0);

  held.erase(held.begin());  // an answer dropped (sent or not) frees its slot
  CHECK(streams.open() == 2);
  CHECK(streams.open("alice") == 1);
  CHECK(code("alice", "a") == "ok");  // opened and dropped at once
  CHECK(streams.open() == 2);
}

namespace {

HttpRequest Request(const std::string& method, const std::string& target,
                    const std::string& headers = "") {
  sindyrl::RequestParser p;
  const std::string text = method + " " + target + " HTTP/1.1\r\nHost: x\r\n" + headers + "\r\n";
  size_t used = 0;
  REQUIRE(p.Feed(text, &used) == sindyrl::RequestParser::Status::kHeadComplete);
  p.ReadBody();
  REQUIRE(p.Feed(std::string_view(text).substr(used), &used) ==
          sindyrl::RequestParser::Status::kMessageComplete);
  return p.request();
}

struct Daemonless {
  sindyrl::SessionRegistry registry;
  sindyrl::Metrics metrics;
  sindyrl::Api api{&registry, &metrics};
  sindyrl::Router router{&api, &metrics, &registry};

  HttpResponse Send(HttpRequest r, const std::string& tenant = sindyrl::kAnonymousTenant) {
    r.tenant = tenant;
    router.Match(r);
    return router.Handle(r);
  }
};

std::string HeaderOf(const HttpResponse& r, const std::string& name) {
  for (const auto& [n, v] : r.headers) {
    if (n == name) return v;
  }
  return "";
}

}  // namespace

TEST_CASE("events: the route finds the tenant's session and answers a stream", "[events]") {
  Daemonless d;
  auto session = d.registry.Create(
      sindyrl::ParseSessionConfig(json::parse(kConfig), sindyrl::ConfigSource::kRequest), "alice");
  const std::string path = "/v1/sessions/" + session->id() + "/events";
  HttpResponse r = d.Send(Request("GET", path), "alice");
  CHECK(r.status == 200);
  CHECK(r.content_type == "text/event-stream");
  CHECK(HeaderOf(r, "Cache-Control") == "no-store");
  CHECK(r.stream);
  CHECK(d.router.events().open() == 1);
  r = HttpResponse{};
  CHECK(d.router.events().open() == 0);

  // Another tenant's session: the answer of an id nobody holds.
  const HttpResponse other = d.Send(Request("GET", path), "bob");
  const HttpResponse none = d.Send(Request("GET", "/v1/sessions/nobody/events"), "bob");
  CHECK(other.status == 404);
  CHECK(json::parse(other.body)["error"]["message"] == "no session '" + session->id() + "'");
  CHECK(none.status == 404);

  const HttpResponse bad = d.Send(Request("GET", path, "Last-Event-ID: x\r\n"), "alice");
  CHECK(bad.status == 400);
  CHECK(json::parse(bad.body)["error"]["code"] == "invalid_argument");
  CHECK(d.Send(Request("POST", path, "Content-Length: 0\r\n"), "alice").status == 405);
}

TEST_CASE("ui: the page and its files, with a policy that allows only this origin", "[ui]") {
  Daemonless d;
  for (const std::string path : {"/ui", "/ui/sessions/abc"}) {
    const HttpResponse r = d.Send(Request("GET", path));
    CHECK(r.status == 200);
    CHECK(r.content_type == "text/html; charset=utf-8");
    CHECK(r.body.find("<html") != std::string::npos);
    CHECK(HeaderOf(r, "Content-Security-Policy") == sindyrl::kUiContentSecurityPolicy);
    CHECK(HeaderOf(r, "X-Content-Type-Options") == "nosniff");
  }
  const HttpResponse js = d.Send(Request("GET", "/ui/assets/app.mjs"));
  CHECK(js.status == 200);
  CHECK(js.content_type == "text/javascript; charset=utf-8");
  CHECK(d.Send(Request("GET", "/ui/assets/uPlot.iife.min.js"))
            .body.rfind("/*! https://github.com/leeoniya/uPlot (v1.6.32)", 0) == 0);
  CHECK(d.Send(Request("GET", "/ui/assets/uPlot.min.css")).content_type ==
        "text/css; charset=utf-8");
  CHECK(d.Send(Request("GET", "/ui/assets/nothing.js")).status == 404);
  CHECK(d.Send(Request("GET", "/ui/assets/index.html")).status == 404);
  CHECK(d.Send(Request("GET", "/ui/assets/..%2Fui_assets.cpp")).status == 404);
  CHECK(d.Send(Request("POST", "/ui", "Content-Length: 0\r\n")).status == 405);
  // Every embedded file is served under its name, with a type.
  for (const sindyrl::UiAsset& a : sindyrl::UiAssets()) {
    INFO(a.name);
    CHECK_FALSE(a.body.empty());
    if (a.name != "index.html") {
      CHECK(d.Send(Request("GET", "/ui/assets/" + std::string(a.name))).body == a.body);
    }
  }
}

TEST_CASE("ui: the page passes the gate without a token, the API and events do not", "[ui]") {
  sindyrl::Authenticator auth =
      sindyrl::Authenticator::Parse("0123456789abcdef0123 alice\n", "tokens");
  const sindyrl::RequestGate gate = sindyrl::MakeRequestGate(
      std::make_shared<const sindyrl::Authenticator>(std::move(auth)), nullptr);
  for (const char* path : {"/ui", "/ui/sessions/abc", "/ui/assets/app.mjs"}) {
    INFO(path);
    HttpRequest r = Request("GET", path);
    CHECK_FALSE(gate.Check(r));
    CHECK(r.tenant.empty());
  }
  for (const char* path : {"/v1/sessions/abc/events", "/v1/sessions", "/uix", "/metrics"}) {
    INFO(path);
    HttpRequest r = Request("GET", path);
    const std::optional<HttpResponse> refused = gate.Check(r);
    REQUIRE(refused);
    CHECK(refused->status == 401);
  }
  HttpRequest with =
      Request("GET", "/v1/sessions/abc/events", "Authorization: Bearer 0123456789abcdef0123\r\n");
  CHECK_FALSE(gate.Check(with));
  CHECK(with.tenant == "alice");
}
