// Idle and slow connections must not starve active clients: connections have threads of
// their own (request slots, --threads, are only taken by a whole request), a request must
// arrive whole within --read-timeout, idle connections close after --keep-alive-timeout and
// sooner under pressure, and past --max-connections a new connection gets 503 at once.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <mutex>
#include <thread>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Whether the peer closes fd within timeout_s (anything it sends first is read and dropped).
bool ClosedWithin(int fd, double timeout_s) {
  const auto start = Clock::now();
  char buf[4096];
  while (Since(start) < timeout_s) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 20) <= 0) continue;
    if (recv(fd, buf, sizeof buf, 0) <= 0) return true;
  }
  return false;
}

bool SendAll(int fd, const std::string& text) {
  return send(fd, text.data(), text.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(text.size());
}

// Clients that hold connections open: `idle` connect and send nothing, `kept` make one
// request and then idle on the keep-alive connection, `slow` trickle an endless header one
// byte every 100 ms. Stopped (and their sockets closed) at destruction.
class Hogs {
 public:
  Hogs(int port, int idle, int kept, int slow) {
    for (int i = 0; i < idle; ++i) fds_.push_back(ConnectLoopback(port));
    for (int i = 0; i < kept; ++i) {
      const int fd = ConnectLoopback(port);
      REQUIRE(SendAll(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"));
      fds_.push_back(fd);
    }
    for (int i = 0; i < slow; ++i) {
      const int fd = ConnectLoopback(port);
      slow_fds_.push_back(fd);
      trickles_.emplace_back([this, fd] {
        const std::string head = "POST /v1/sessions HTTP/1.1\r\nHost: x\r\nX-Slow: ";
        for (size_t k = 0; !stop_; ++k) {
          const char c = k < head.size() ? head[k] : 'a';
          if (send(fd, &c, 1, MSG_NOSIGNAL) != 1) break;  // the daemon closed it
          ++bytes_;
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
        {
          std::lock_guard lock(mu_);
          if (finished_ == 0) first_finish_ = Clock::now();
        }
        finished_ = finished_ + 1;
      });
    }
  }
  ~Hogs() {
    stop_ = true;
    for (auto& t : trickles_) t.join();
    for (int fd : fds_) close(fd);
    for (int fd : slow_fds_) close(fd);
  }
  const std::vector<int>& slow_fds() const { return slow_fds_; }
  const std::vector<int>& fds() const { return fds_; }
  int finished() const { return finished_; }
  // Seconds from construction to the first slow client's end (the daemon closing it); -1 if
  // none has ended.
  double first_finish() {
    std::lock_guard lock(mu_);
    return finished_ == 0 ? -1.0 : std::chrono::duration<double>(first_finish_ - created_).count();
  }
  double age() const { return Since(created_); }
  long bytes() const { return bytes_; }

 private:
  std::vector<int> fds_, slow_fds_;
  std::vector<std::thread> trickles_;
  std::atomic<bool> stop_{false};
  std::atomic<int> finished_{0};
  const Clock::time_point created_ = Clock::now();
  std::mutex mu_;
  Clock::time_point first_finish_;
  std::atomic<long> bytes_{0};
};

}  // namespace

TEST_CASE("idle and slow connections do not starve an active client", "[slow_clients]") {
  const int threads = 2;
  Daemon d(
      {"--threads", std::to_string(threads), "--read-timeout", "3", "--keep-alive-timeout", "10"});
  // 2 × threads of each kind: every request slot and more, as a fixed pool would have had.
  Hogs hogs(d.port(), 2 * threads, 2 * threads, 2 * threads);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // all of them are in

  httplib::Client cli("127.0.0.1", d.port());
  cli.set_tcp_nodelay(true);
  cli.set_keep_alive(true);
  cli.set_connection_timeout(5);
  cli.set_read_timeout(5);  // a starved request fails here
  const auto start = Clock::now();
  int served = 0;
  double slowest = 0.0;
  std::string id;
  {
    auto created = cli.Post("/v1/sessions", LinearConfig().dump(), "application/json");
    REQUIRE(created);
    REQUIRE(created->status == 201);
    id = json::parse(created->body)["id"];
    ++served;
  }
  // A fixed number of requests while every hog is still open (the slow ones are cut at 3 s),
  // each of which a starved daemon would time out: a count, so a slow machine does not fail
  // by serving fewer.
  constexpr int kPairs = 12;
  for (int pair = 0; pair < kPairs; ++pair) {
    const auto t0 = Clock::now();
    auto r = cli.Post("/v1/sessions/" + id + "/transitions",
                      EulerTransitions(5, 0.1, served).dump(), "application/json");
    REQUIRE(r);
    REQUIRE(r->status == 200);
    auto a = cli.Post("/v1/sessions/" + id + "/act", R"({"x": [0.1, 0.0]})", "application/json");
    REQUIRE(a);
    REQUIRE(a->status == 200);
    served += 2;
    slowest = std::max(slowest, Since(t0));
  }
  INFO("served " << served << " requests in " << Since(start) << " s beside " << 6 * threads
                 << " hogging connections; slowest pair " << slowest * 1000 << " ms");
  CHECK(slowest < 5.0);
  // The slow ones were still trickling all along, unless this machine was so slow that the
  // active phase outlasted their --read-timeout; they must not be cut before it either way.
  const double active_until = hogs.age();
  INFO("active until " << active_until << " s, first slow client cut at " << hogs.first_finish()
                       << " s after they connected");
  CHECK((hogs.finished() == 0 || active_until >= 2.9));
  CHECK((hogs.first_finish() < 0 || hogs.first_finish() >= 2.9));

  // The slow ones are cut off at --read-timeout (3 s after they connected), with a 408.
  for (int fd : hogs.slow_fds()) {
    const std::string answer = ReadUntilClosed(fd, 4.0);
    INFO(answer);
    CHECK(answer.rfind("HTTP/1.1 408", 0) == 0);
    CHECK(answer.find("\"request_timeout\"") != std::string::npos);
  }
  CHECK(Since(start) < 6.0);
  // The connections that sent nothing are closed too (408, as nginx does); the kept ones got
  // their answer and stay open until --keep-alive-timeout.
  const std::string text = d.Get("/metrics").text;
  INFO(text);
  CHECK(MetricValue(text, "sindyrld_connections_closed_total{reason=\"request_timeout\"}") ==
        4 * threads);
  CHECK(MetricValue(text, "sindyrld_connections_refused_total") == 0);
  CHECK(MetricValue(text, "sindyrld_connections_open") >= 2 * threads + 1);
}

TEST_CASE("past --max-connections a new connection gets 503 at once and is served again later",
          "[slow_clients]") {
  Daemon d({"--max-connections", "6", "--read-timeout", "2"});
  Reply r;
  {
    Hogs hogs(d.port(), 0, 0, 6);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const auto start = Clock::now();
    const std::string answer =
        RawExchange(d.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n", 3.0);
    INFO(answer);
    CHECK(answer.rfind("HTTP/1.1 503", 0) == 0);
    CHECK(answer.find("\"unavailable\"") != std::string::npos);
    CHECK(answer.find("--max-connections") != std::string::npos);
    CHECK(answer.find("Retry-After: 1") != std::string::npos);
    CHECK(Since(start) < 1.0);
    // The slow ones are cut at 2 s; then there is room again.
    std::this_thread::sleep_for(std::chrono::milliseconds(2500));
    r = d.Get("/healthz");
  }
  CHECK(r.status == 200);
  const std::string text = d.Get("/metrics").text;
  CHECK(MetricValue(text, "sindyrld_connections_refused_total") >= 1);
  CHECK(d.log().find("refusing connections") != std::string::npos);
}

TEST_CASE("under pressure idle keep-alive connections are closed to make room", "[slow_clients]") {
  Daemon d({"--max-connections", "8", "--keep-alive-timeout", "60", "--read-timeout", "30"});
  // Five clients served once, below the high-water mark (6 of 8), then idle.
  Hogs kept(d.port(), 0, 5, 0);
  for (int fd : kept.fds()) {
    const std::string answer = ReadUntilClosed(fd, 0.3);
    INFO(answer);
    CHECK(answer.rfind("HTTP/1.1 200", 0) == 0);
    CHECK(answer.find("Connection: close") == std::string::npos);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // idle past kEvictAfter
  // Three slow clients take the daemon to 8 open: idle ones are closed until it is below 6.
  Hogs slow(d.port(), 0, 0, 3);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  int closed = 0;
  for (int fd : kept.fds()) {
    if (ClosedWithin(fd, 0.05)) ++closed;
  }
  CHECK(closed >= 3);
  const auto start = Clock::now();
  const Reply r = d.Get("/healthz");
  CHECK(r.status == 200);
  CHECK(Since(start) < 1.0);
  const std::string text = d.Get("/metrics").text;
  INFO(text);
  // This test's own connection may push it over the mark again: one or two more may go.
  CHECK(MetricValue(text, "sindyrld_connections_closed_total{reason=\"evicted\"}") >= closed);
  CHECK(MetricValue(text, "sindyrld_connections_closed_total{reason=\"evicted\"}") <= 5);
  CHECK(MetricValue(text, "sindyrld_connections_refused_total") == 0);
}

TEST_CASE("an idle keep-alive connection is closed after --keep-alive-timeout", "[slow_clients]") {
  Daemon d({"--keep-alive-timeout", "1"});
  const int fd = ConnectLoopback(d.port());
  REQUIRE(SendAll(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"));
  const auto start = Clock::now();
  const std::string answer = ReadUntilClosed(fd, 4.0);  // until the daemon closes it
  close(fd);
  CHECK(answer.rfind("HTTP/1.1 200", 0) == 0);
  CHECK(answer.find("Keep-Alive: timeout=1") != std::string::npos);
  CHECK(Since(start) > 0.8);
  CHECK(Since(start) < 2.5);
}

TEST_CASE("past --max-connections-per-address one address gets 503 at once", "[slow_clients]") {
  Daemon d({"--max-connections-per-address", "3", "--read-timeout", "2"});
  {
    Hogs hogs(d.port(), 0, 0, 3);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const auto start = Clock::now();
    const std::string answer =
        RawExchange(d.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n", 3.0);
    INFO(answer);
    CHECK(answer.rfind("HTTP/1.1 503", 0) == 0);
    CHECK(answer.find("\"unavailable\"") != std::string::npos);
    CHECK(answer.find("--max-connections-per-address") != std::string::npos);
    CHECK(answer.find("Retry-After: 1") != std::string::npos);
    CHECK(Since(start) < 1.0);
  }
  // Once the hogs have gone, the address is served again.
  const auto wait = Clock::now();
  Reply r;
  while (Since(wait) < 5.0 && (r = d.Get("/healthz")).status != 200) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  CHECK(r.status == 200);
  const std::string text = d.Get("/metrics").text;
  CHECK(MetricValue(text, "sindyrld_connections_refused_per_address_total") >= 1);
  CHECK(MetricValue(text, "sindyrld_connections_refused_total") == 0);
}
