// Tests that break the daemon on purpose: SIGTERM with requests in flight, and many clients
// on many sessions at once. Loopback only, a few seconds each.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

std::unique_ptr<httplib::Client> NewClient(int port, int read_timeout_s = 30) {
  auto cli = std::make_unique<httplib::Client>("127.0.0.1", port);
  cli->set_tcp_nodelay(true);
  cli->set_keep_alive(true);
  cli->set_connection_timeout(5);
  cli->set_read_timeout(read_timeout_s);
  return cli;
}

// Four states, one action, a cubic library (56 features) and a large population: one act
// plans for a good fraction of a second, so requests are surely in flight when SIGTERM comes.
json HeavyConfig() {
  return json::parse(R"({
    "name": "heavy",
    "state_names": ["a", "b", "c", "d"],
    "action_names": ["u"],
    "dt": 0.05,
    "action_bounds": {"low": [-1], "high": [1]},
    "model": {"kind": "sindy", "library": {"polynomial_degree": 3},
              "optimizer": {"threshold": 0.01, "alpha": 1e-6}},
    "refit": {"every": 0, "window": 0, "min_samples": 0},
    "planner": {"kind": "random_shooting", "horizon": 300, "population": 16000, "seed": 5},
    "cost": {"terms": [{"state": "a", "target": 1.0}, {"action": "u", "weight": 0.01}]}
  })");
}

// n transitions of a stable linear system in four states.
json HeavyTransitions(int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  json list = json::array();
  for (int i = 0; i < n; ++i) {
    const double a = uni(rng), b = uni(rng), c = uni(rng), d = uni(rng), u = uni(rng);
    const double dt = 0.05;
    list.push_back({{"x", {a, b, c, d}},
                    {"u", {u}},
                    {"x_next", {a + dt * b, b + dt * (u - a), c + dt * (d - c), d - dt * c}}});
  }
  return {{"transitions", list}};
}

// A request sent in two parts over a raw socket: the headers and half the body now, the rest
// when Finish() is called, which then reads the answer until the peer closes.
class SplitRequest {
 public:
  SplitRequest(int port, const std::string& request, size_t first_part)
      : request_(request), first_(first_part) {
    fd_ = ConnectLoopback(port);
    REQUIRE(Send(0, first_));
  }
  ~SplitRequest() { close(fd_); }

  std::string Finish(double timeout_s) {
    Send(first_, request_.size());  // may fail if the daemon closed: the answer says so
    std::string received;
    const auto start = Clock::now();
    char buf[4096];
    while (Since(start) < timeout_s) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) break;
      received.append(buf, static_cast<size_t>(n));
      if (received.find("\r\n\r\n") != std::string::npos &&
          received.find("}\n") != std::string::npos) {
        break;  // a whole JSON answer
      }
    }
    return received;
  }

 private:
  bool Send(size_t from, size_t to) {
    while (from < to) {
      const ssize_t n = send(fd_, request_.data() + from, to - from, MSG_NOSIGNAL);
      if (n <= 0) return false;
      from += static_cast<size_t>(n);
    }
    return true;
  }
  int fd_ = -1;
  std::string request_;
  size_t first_;
};

// Whether a fresh TCP connection to the port is accepted and answered.
bool NewConnectionAnswered(int port) {
  httplib::Client cli("127.0.0.1", port);
  cli.set_connection_timeout(1);
  cli.set_read_timeout(2);
  const auto r = cli.Get("/healthz");
  return static_cast<bool>(r);
}

// sindyrld_connections_accepted_total, read over `probe`'s own connection.
double Accepted(httplib::Client& probe) {
  const auto r = probe.Get("/metrics");
  return r ? MetricValue(r->body, "sindyrld_connections_accepted_total") : -1;
}

}  // namespace

TEST_CASE("SIGTERM during traffic: requests in flight complete and the daemon exits 0",
          "[faults]") {
  Daemon d({"--threads", "8"});
  const std::string heavy = d.CreateSession(HeavyConfig());
  REQUIRE(d.Post(S(heavy, "/transitions"), HeavyTransitions(400, 1)).status == 200);
  REQUIRE(d.Post(S(heavy, "/refit"), json::object()).status == 200);
  // The first act of a session also allocates its planner's scratch and starts its helper
  // thread, several times a warm act's cost: time warm acts, the kind the test sends.
  double act_seconds = 1e9;
  for (int i = 0; i < 3; ++i) {
    const auto t_act = Clock::now();
    REQUIRE(d.Post(S(heavy, "/act"), {{"x", {0.1, 0.2, 0.3, 0.4}}}).status == 200);
    act_seconds = std::min(act_seconds, Since(t_act));
  }
  // A second session takes the large transition batches and refits.
  const std::string bulk = d.CreateSession(HeavyConfig());
  const json big_batch = HeavyTransitions(20000, 2);  // ~2.5 MB of JSON
  REQUIRE(d.Post(S(bulk, "/transitions"), big_batch).status == 200);

  // Kinds of in-flight request: planning-heavy acts, a large batch, a refit of a large window.
  struct Outcome {
    std::string what;
    int status = 0;
    std::string error;
    double sent_at = 0, answered_at = 0;  // seconds since `start`
  };
  std::vector<Outcome> outcomes;
  // Enough acts that planning them one after another takes ~0.2 s, whatever this machine's
  // speed: the signal must find several of them still running or waiting for the session.
  const int acts = std::clamp(static_cast<int>(std::ceil(0.2 / act_seconds)), 6, 40);
  for (int i = 0; i < acts; ++i) outcomes.push_back({"act", 0, "", 0, 0});
  outcomes.push_back({"transitions", 0, "", 0, 0});
  outcomes.push_back({"refit", 0, "", 0, 0});
  // Serialised before the clock starts: on a loaded machine the dump alone can outlast the
  // 100 ms before SIGTERM, and the request would then meet a closed socket, not a stopping
  // daemon.
  const std::string big_body = big_batch.dump();
  // One keep-alive connection that reads the accept counter; it is counted before the burst.
  auto probe = NewClient(d.port());
  probe->set_keep_alive(true);
  const double accepted_before = Accepted(*probe);
  const auto start = Clock::now();
  std::vector<std::thread> clients;
  for (size_t i = 0; i < outcomes.size(); ++i) {
    clients.emplace_back([&, i] {
      auto cli = NewClient(d.port());
      Outcome& o = outcomes[i];
      o.sent_at = Since(start);
      const httplib::Result r = [&] {
        if (o.what == "act") {
          return cli->Post(S(heavy, "/act"), json({{"x", {0.1 * i, 0.2, 0.3, 0.4}}}).dump(),
                           "application/json");
        }
        if (o.what == "transitions") {
          return cli->Post(S(bulk, "/transitions"), big_body, "application/json");
        }
        return cli->Post(S(bulk, "/refit"), json({{"window", 0}}).dump(), "application/json");
      }();
      o.answered_at = Since(start);
      if (r) {
        o.status = r->status;
      } else {
        o.error = httplib::to_string(r.error());
      }
    });
  }
  // Idle keep-alive connections too: shutdown must not wait for them to speak.
  std::vector<std::unique_ptr<httplib::Client>> idle;
  for (int i = 0; i < 4; ++i) {
    idle.push_back(NewClient(d.port()));
    REQUIRE(idle.back()->Get("/healthz"));
  }
  // A request half sent when the signal comes: it is in flight too.
  const std::string small_batch = HeavyTransitions(3, 3).dump();
  SplitRequest split(d.port(),
                     "POST " + S(bulk, "/transitions") +
                         " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                         "Content-Length: " +
                         std::to_string(small_batch.size()) + "\r\n\r\n" + small_batch,
                     small_batch.size() / 2);
  // Every request's connection accepted before the signal: a client thread that the scheduler
  // held back until after it would meet a closed socket, not a stopping daemon (seen on a
  // loaded CI machine). A connection accepted but not yet read has a grace period to arrive.
  const int expected = static_cast<int>(outcomes.size()) + 4 + 1;  // + idle ones + the split one
  const auto wait_accepts = Clock::now();
  while (Accepted(*probe) < accepted_before + expected && Since(wait_accepts) < 10.0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  REQUIRE(Accepted(*probe) >= accepted_before + expected);
  // Signal while most of the acts still run (one session: they plan one after another).
  const double sigterm_at = Since(start);
  REQUIRE(kill(d.process().pid(), SIGTERM) == 0);

  // Once the daemon says it is stopping, a new connection gets no answer.
  const auto wait_log = Clock::now();
  while (d.log().find("stopping (SIGTERM)") == std::string::npos && Since(wait_log) < 5.0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  REQUIRE(d.log().find("stopping (SIGTERM)") != std::string::npos);
  // The log line comes just before the listening socket closes.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const double probe_at = Since(start);
  const bool answered_after_stop = NewConnectionAnswered(d.port());
  const std::string split_answer = split.Finish(5.0);

  for (auto& t : clients) t.join();
  const int exit_status = d.process().Wait(15.0);
  const double exited_at = Since(start);

  std::printf(
      "faults/SIGTERM: one act plans for %.3f s; SIGTERM at %.3f s, new-connection probe at "
      "%.3f s, exit at %.3f s\n",
      act_seconds, sigterm_at, probe_at, exited_at);
  int in_flight_at_sigterm = 0;
  for (const Outcome& o : outcomes) {
    std::printf("  %-11s sent %.3f s answered %.3f s status %d %s\n", o.what.c_str(), o.sent_at,
                o.answered_at, o.status, o.error.c_str());
    if (o.answered_at > sigterm_at) ++in_flight_at_sigterm;
  }
  INFO(d.log().substr(d.log().size() > 4000 ? d.log().size() - 4000 : 0));
  for (const Outcome& o : outcomes) {
    INFO(o.what << " answered at " << o.answered_at << " s: " << o.error);
    CHECK(o.status == 200);
  }
  // The test tests what it says only if requests were still running when the signal came.
  CHECK(in_flight_at_sigterm >= 3);
  INFO("the request half sent at SIGTERM got: " << split_answer);
  CHECK(split_answer.rfind("HTTP/1.1 200", 0) == 0);
  CHECK_FALSE(answered_after_stop);
  CHECK(exit_status == 0);
  CHECK(exited_at - sigterm_at < 10.0);
  CHECK(d.log().find("stopped") != std::string::npos);
}

TEST_CASE("load: many keep-alive clients on many sessions get no 5xx and lose no transition",
          "[faults][slow]") {
  // --threads is the daemon's default (8): each connection has its own thread and --threads
  // bounds the requests handled at once, so 24 keep-alive clients are three per slot.
  constexpr int kSessions = 50;
  constexpr int kClients = 24;
  // A count, not a duration: the same load on a fast machine and on a slow one.
  constexpr int kRequestsPerClient = 400;
  Daemon d({"--threads", "8", "--log-level", "warn"});
  json config = LinearConfig();
  config["refit"] = {{"every", 20}, {"window", 100}, {"min_samples", 20}};
  config["planner"] = {{"kind", "random_shooting"}, {"horizon", 10}, {"population", 32}};
  std::vector<std::string> ids;
  for (int i = 0; i < kSessions; ++i) ids.push_back(d.CreateSession(config));

  std::vector<std::atomic<int64_t>> acknowledged(kSessions);
  std::mutex mu;
  std::map<int, int64_t> statuses;  // 0: no HTTP answer
  std::map<std::string, int64_t> transport_errors;
  std::vector<std::string> samples;  // a few unexpected answers, for the report
  std::atomic<int64_t> requests{0};
  const auto start = Clock::now();
  std::vector<std::thread> clients;
  for (int c = 0; c < kClients; ++c) {
    clients.emplace_back([&, c] {
      auto cli = NewClient(d.port());
      std::mt19937_64 rng(1000 + c);
      std::uniform_real_distribution<double> uni(-1.0, 1.0);
      std::map<int, int64_t> local;
      const auto transition = [&](bool with_t) {
        const double p = uni(rng), v = uni(rng), u = uni(rng);
        json t = {{"x", {p, v}}, {"u", {u}}, {"x_next", {p + 0.1 * v, v + 0.1 * u}}};
        if (with_t) t["t"] = 0.0;
        return t;
      };
      for (int request = 0; request < kRequestsPerClient; ++request) {
        const int s = static_cast<int>(rng() % kSessions);
        const int op = static_cast<int>(rng() % 10);
        int64_t pushed = 0;
        const bool may_be_not_ready = op == 8;  // GET model before the first automatic refit
        const httplib::Result r = [&] {
          if (op < 4) {
            pushed = 1 + static_cast<int64_t>(rng() % 5);
            json list = json::array();
            for (int64_t k = 0; k < pushed; ++k) list.push_back(transition(false));
            return cli->Post(S(ids[s], "/transitions"), json({{"transitions", list}}).dump(),
                             "application/json");
          }
          if (op < 6) {
            pushed = 1;
            return cli->Post(S(ids[s], "/step"), json({{"transition", transition(true)}}).dump(),
                             "application/json");
          }
          if (op < 8) {
            return cli->Post(S(ids[s], "/act"), json({{"x", {uni(rng), uni(rng)}}}).dump(),
                             "application/json");
          }
          if (op == 8) return cli->Get(S(ids[s], "/model"));
          return cli->Get(S(ids[s]));
        }();
        ++requests;
        const int status = r ? r->status : 0;
        ++local[status];
        const bool ok = status == 200 || (may_be_not_ready && status == 409);
        if (ok && pushed > 0) acknowledged[static_cast<size_t>(s)] += pushed;
        if (!ok) {
          std::lock_guard lock(mu);
          if (!r) ++transport_errors[httplib::to_string(r.error())];
          if (samples.size() < 5)
            samples.push_back(std::to_string(status) + " " + (r ? r->body : ""));
        }
      }
      std::lock_guard lock(mu);
      for (const auto& [k, v] : local) statuses[k] += v;
    });
  }
  for (auto& t : clients) t.join();
  const double seconds = Since(start);

  int64_t ok = 0, server_errors = 0, dropped = 0, other = 0;
  for (const auto& [status, n] : statuses) {
    if (status == 200 || status == 409) {
      ok += n;
    } else if (status >= 500) {
      server_errors += n;
    } else if (status == 0) {
      dropped += n;
    } else {
      other += n;
    }
  }
  std::printf(
      "faults/load: %d clients, %d sessions, %lld requests in %.2f s (%.0f/s): %lld answered "
      "200/409, %lld 5xx, %lld without an answer, %lld other\n",
      kClients, kSessions, static_cast<long long>(requests.load()), seconds,
      static_cast<double>(requests.load()) / seconds, static_cast<long long>(ok),
      static_cast<long long>(server_errors), static_cast<long long>(dropped),
      static_cast<long long>(other));
  for (const auto& [status, n] : statuses) {
    std::printf("  status %d: %lld\n", status, static_cast<long long>(n));
  }
  for (const auto& [e, n] : transport_errors) {
    std::printf("  transport error %s: %lld\n", e.c_str(), static_cast<long long>(n));
  }
  for (const std::string& s : samples) INFO(s);
  CHECK(server_errors == 0);
  CHECK(dropped == 0);
  CHECK(other == 0);
  CHECK(requests == kClients * kRequestsPerClient);

  // Every acknowledged transition is stored, and nothing else.
  int mismatched = 0;
  int64_t stored = 0;
  for (int i = 0; i < kSessions; ++i) {
    const Reply r = d.Get(S(ids[static_cast<size_t>(i)]));
    REQUIRE(r.status == 200);
    const int64_t size = r.body["buffer_size"].get<int64_t>();
    stored += size;
    if (size != acknowledged[static_cast<size_t>(i)]) {
      ++mismatched;
      UNSCOPED_INFO("session " << i << ": buffer_size " << size << ", acknowledged "
                               << acknowledged[static_cast<size_t>(i)].load());
    }
  }
  std::printf("  transitions stored: %lld in %d sessions\n", static_cast<long long>(stored),
              kSessions);
  CHECK(mismatched == 0);
  CHECK(d.Get("/healthz").status == 200);
  CHECK(d.process().Stop(SIGTERM) == 0);
}
