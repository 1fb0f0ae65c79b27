// The connection server in-process (server/http/http_server.hpp) with a small test handler:
// streamed answers until the client goes or the server stops, the per-address cap, and idle
// connection threads that exit. The daemon's own behaviour is tested through the real binary
// in tests/integration.

#include "http/http_server.hpp"

#include <arpa/inet.h>
#include <dirent.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <csignal>
#include <string>
#include <thread>
#include <vector>

using sindyrl::HttpRequest;
using sindyrl::HttpResponse;
using Clock = std::chrono::steady_clock;

namespace {

const bool kSigpipeIgnored = [] {
  std::signal(SIGPIPE, SIG_IGN);
  return true;
}();

double Since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// /three: three chunks; /stream: a tick every 10 ms until the client or the server goes;
// /big: 64 MiB; anything else: 200 "ok".
class TestHandler : public sindyrl::HttpHandler {
 public:
  std::optional<HttpResponse> Admit(HttpRequest&) override { return std::nullopt; }
  HttpResponse Handle(HttpRequest& request) override {
    HttpResponse r;
    r.content_type = "text/event-stream";
    if (request.path == "/three") {
      r.stream = [this](sindyrl::StreamSink& sink) {
        ++producers;
        for (int i = 0; i < 3; ++i) sink.Write("tick" + std::to_string(i) + "\n");
      };
    } else if (request.path == "/stream") {
      r.stream = [this](sindyrl::StreamSink& sink) {
        ++producers;
        for (int i = 0; sink.Open(); ++i) {
          if (!sink.Write("data: " + std::to_string(i) + "\n\n")) break;
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        ++producers_returned;
      };
    } else if (request.path == "/big") {
      r.content_type = "text/plain";
      r.body.assign(64u << 20, 'x');
    } else {
      r.content_type = "text/plain";
      r.body = "ok";
    }
    return r;
  }
  void Answered(const HttpRequest&, const HttpResponse&, double seconds) override {
    last_seconds = seconds;
    ++answered;
  }

  std::atomic<int> producers{0};
  std::atomic<int> producers_returned{0};
  std::atomic<int> answered{0};
  std::atomic<double> last_seconds{0};
};

class Server {
 public:
  explicit Server(sindyrl::HttpServerOptions o = {}) {
    o.host = "127.0.0.1";
    o.port = 0;
    server_ = std::make_unique<sindyrl::HttpServer>(o, &handler, &counters);
    port = server_->Bind();
    listener_ = std::thread([this] { listened = server_->Listen(); });
  }
  ~Server() { Stop(); }
  void Stop() {
    server_->Stop();
    if (listener_.joinable()) listener_.join();
  }

  TestHandler handler;
  sindyrl::ConnectionCounters counters;
  int port = 0;
  std::atomic<bool> listened{false};

 private:
  std::unique_ptr<sindyrl::HttpServer> server_;
  std::thread listener_;
};

int Connect(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  REQUIRE(fd >= 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  REQUIRE(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0);
  return fd;
}

void Send(int fd, const std::string& text) {
  REQUIRE(send(fd, text.data(), text.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(text.size()));
}

// Reads until `until` appears (or, when empty, until the peer closes) or the timeout.
std::string Read(int fd, double timeout_s, const std::string& until = "", bool* closed = nullptr) {
  std::string got;
  const auto start = Clock::now();
  char buf[4096];
  if (closed) *closed = false;
  while (Since(start) < timeout_s) {
    if (!until.empty() && got.find(until) != std::string::npos) break;
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 20) <= 0) continue;
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) {
      if (closed) *closed = true;
      break;
    }
    got.append(buf, static_cast<size_t>(n));
  }
  return got;
}

size_t ThreadsOfThisProcess() {
  size_t n = 0;
  if (DIR* d = opendir("/proc/self/task")) {
    while (dirent* e = readdir(d)) n += e->d_name[0] != '.';
    closedir(d);
  }
  return n;
}

}  // namespace

TEST_CASE("a streamed answer is chunked in HTTP/1.1 and ends the connection", "[http][server]") {
  Server s;
  const int fd = Connect(s.port);
  Send(fd, "GET /three HTTP/1.1\r\nHost: x\r\n\r\n");
  bool closed = false;
  const std::string got = Read(fd, 5.0, "", &closed);
  close(fd);
  INFO(got);
  CHECK(closed);
  CHECK(got.rfind("HTTP/1.1 200 OK\r\n", 0) == 0);
  CHECK(got.find("\r\nTransfer-Encoding: chunked\r\n") != std::string::npos);
  CHECK(got.find("\r\nContent-Type: text/event-stream\r\n") != std::string::npos);
  CHECK(got.find("\r\nConnection: close\r\n") != std::string::npos);
  CHECK(got.find("Content-Length") == std::string::npos);
  const std::string body = got.substr(got.find("\r\n\r\n") + 4);
  CHECK(body == "6\r\ntick0\n\r\n6\r\ntick1\n\r\n6\r\ntick2\n\r\n0\r\n\r\n");

  // HTTP/1.0: the bytes as they are, delimited by the close; HEAD: no producer at all.
  const int fd10 = Connect(s.port);
  Send(fd10, "GET /three HTTP/1.0\r\n\r\n");
  const std::string raw = Read(fd10, 5.0);
  close(fd10);
  CHECK(raw.substr(raw.find("\r\n\r\n") + 4) == "tick0\ntick1\ntick2\n");
  CHECK(raw.find("Transfer-Encoding") == std::string::npos);
  const int head = Connect(s.port);
  Send(head, "HEAD /three HTTP/1.1\r\nHost: x\r\n\r\n");
  const std::string h = Read(head, 5.0);
  close(head);
  CHECK(h.size() == h.find("\r\n\r\n") + 4);
  CHECK(s.handler.producers == 2);
}

TEST_CASE("a stream's producer returns once the client goes or the server stops",
          "[http][server]") {
  Server s;
  const int fd = Connect(s.port);
  Send(fd, "GET /stream HTTP/1.1\r\nHost: x\r\n\r\n");
  const std::string got = Read(fd, 5.0, "data: 2\n\n");
  CHECK(got.find("data: 0\n\n") != std::string::npos);
  close(fd);
  const auto start = Clock::now();
  while (s.handler.producers_returned < 1 && Since(start) < 5.0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  CHECK(s.handler.producers_returned == 1);
  CHECK(Since(start) < 2.0);

  const int fd2 = Connect(s.port);
  Send(fd2, "GET /stream HTTP/1.1\r\nHost: x\r\n\r\n");
  Read(fd2, 5.0, "data: 1\n\n");
  const auto stop = Clock::now();
  s.Stop();  // returns once the connection is done
  CHECK(Since(stop) < 3.0);
  CHECK(s.handler.producers_returned == 2);
  CHECK(s.listened);
  bool closed = false;
  const std::string tail = Read(fd2, 2.0, "", &closed);
  CHECK(closed);
  CHECK(tail.size() >= 5);
  CHECK(tail.substr(tail.size() - 5) == "0\r\n\r\n");  // ended cleanly
  close(fd2);
}

TEST_CASE("past --max-connections-per-address one address gets 503 and others are served",
          "[http][server]") {
  sindyrl::HttpServerOptions o;
  o.max_connections_per_address = 2;
  Server s(o);
  const int a = Connect(s.port);
  const int b = Connect(s.port);
  Send(a, "GET / HTTP/1.1\r\nHost: x\r\n\r\n");
  Send(b, "GET / HTTP/1.1\r\nHost: x\r\n\r\n");
  CHECK(Read(a, 2.0, "ok").find("200 OK") != std::string::npos);
  CHECK(Read(b, 2.0, "ok").find("200 OK") != std::string::npos);
  const int c = Connect(s.port);
  bool closed = false;
  const std::string refused = Read(c, 2.0, "", &closed);
  close(c);
  INFO(refused);
  CHECK(closed);
  CHECK(refused.rfind("HTTP/1.1 503", 0) == 0);
  CHECK(refused.find("--max-connections-per-address") != std::string::npos);
  CHECK(refused.find("\r\nRetry-After: 1\r\n") != std::string::npos);
  CHECK(s.counters.refused_per_address == 1);
  CHECK(s.counters.refused == 0);
  close(a);
  // Once one of its connections is gone, the address is served again.
  const auto start = Clock::now();
  std::string again;
  while (Since(start) < 3.0) {
    const int d = Connect(s.port);
    Send(d, "GET / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
    again = Read(d, 2.0);
    close(d);
    if (again.rfind("HTTP/1.1 200", 0) == 0) break;
  }
  CHECK(again.rfind("HTTP/1.1 200", 0) == 0);
  close(b);
}

TEST_CASE("connection threads beyond the spares exit once idle", "[http][server]") {
  sindyrl::HttpServerOptions o;
  o.spare_threads = 2;
  o.thread_idle_exit = 0.3;
  Server s(o);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const size_t before = ThreadsOfThisProcess();
  std::vector<int> fds;
  for (int i = 0; i < 12; ++i) {
    fds.push_back(Connect(s.port));
    Send(fds.back(), "GET / HTTP/1.1\r\nHost: x\r\n\r\n");
  }
  for (int fd : fds) REQUIRE(Read(fd, 2.0, "ok").find("200 OK") != std::string::npos);
  const size_t busy = ThreadsOfThisProcess();
  CHECK(busy >= before + 10);  // a thread per open connection
  for (int fd : fds) close(fd);
  const auto start = Clock::now();
  size_t after = busy;
  while (Since(start) < 5.0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    after = ThreadsOfThisProcess();
    if (after <= before) break;
  }
  INFO("threads: " << before << " before, " << busy << " with 12 connections, " << after
                   << " after");
  CHECK(after <= before);
  // And the server still serves.
  const int fd = Connect(s.port);
  Send(fd, "GET / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
  CHECK(Read(fd, 2.0).rfind("HTTP/1.1 200", 0) == 0);
  close(fd);
}

TEST_CASE("a client that does not read its answer is cut off at the write timeout",
          "[http][server]") {
  sindyrl::HttpServerOptions o;
  o.write_timeout = 0.5;
  Server s(o);
  const int fd = Connect(s.port);
  const int small = 4096;
  setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  Send(fd, "GET /big HTTP/1.1\r\nHost: x\r\n\r\n");
  const auto start = Clock::now();
  while (s.handler.answered < 1 && Since(start) < 10.0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  CHECK(s.handler.answered == 1);
  INFO("the answer was given up after " << s.handler.last_seconds << " s");
  CHECK(s.handler.last_seconds >= 0.4);
  CHECK(s.handler.last_seconds < 3.0);
  // Others are served meanwhile and after.
  const int other = Connect(s.port);
  Send(other, "GET / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
  CHECK(Read(other, 2.0).rfind("HTTP/1.1 200", 0) == 0);
  close(other);
  close(fd);
}
