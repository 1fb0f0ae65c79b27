#include "http/http_connections.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "spdlog/spdlog.h"

namespace sindyrl {
namespace {

using Clock = std::chrono::steady_clock;

// Waits are cut into slices so a stopping server or an eviction is noticed quickly.
constexpr int kSliceMs = 100;
constexpr std::chrono::seconds kStopGrace{1};

Clock::time_point After(double seconds) {
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

// Set by the pool for a connection over the cap: process_and_close_socket answers 503 and
// closes without reading.
thread_local bool t_refuse = false;

// ---------------------------------------------------------------------------------------------
// One thread per connection, created on demand up to `max`; beyond it the accept thread runs
// the task itself with t_refuse set (a few non-blocking syscalls), so neither threads nor the
// queue of open sockets can grow without bound.
class ConnectionPool : public httplib::TaskQueue {
 public:
  // `spare` threads start at once, so that a burst of connections is accepted without a
  // thread being created per connection in the accept thread.
  ConnectionPool(size_t max, size_t spare) : max_(max) {
    std::lock_guard lock(mu_);
    for (size_t i = 0; i < std::min(max, spare); ++i) threads_.emplace_back([this] { Work(); });
  }
  ~ConnectionPool() override = default;

  void enqueue(std::function<void()> fn) override {
    std::unique_lock lock(mu_);
    if (busy_ >= max_ || shutdown_) {
      lock.unlock();
      t_refuse = true;
      fn();
      t_refuse = false;
      return;
    }
    ++busy_;
    jobs_.push_back(std::move(fn));
    if (jobs_.size() > idle_) {
      threads_.emplace_back([this] { Work(); });
    } else {
      cv_.notify_one();
    }
  }

  void shutdown() override {
    {
      std::lock_guard lock(mu_);
      shutdown_ = true;
    }
    cv_.notify_all();
    for (auto& t : threads_) t.join();
  }

 private:
  void Work() {
    std::unique_lock lock(mu_);
    while (true) {
      ++idle_;
      cv_.wait(lock, [this] { return !jobs_.empty() || shutdown_; });
      --idle_;
      if (jobs_.empty()) return;  // shutting down
      std::function<void()> fn = std::move(jobs_.front());
      jobs_.pop_front();
      lock.unlock();
      fn();
      lock.lock();
      --busy_;
    }
  }

  const size_t max_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  std::vector<std::thread> threads_;  // touched only under mu_ (enqueue) and in shutdown()
  size_t busy_ = 0;                   // queued or running connections
  size_t idle_ = 0;                   // threads waiting for a job
  bool shutdown_ = false;
};

// ---------------------------------------------------------------------------------------------
// A socket stream whose reads share one deadline per request and whose writes share one per
// response (httplib's SocketStream has a timeout per call).
class DeadlineStream : public httplib::Stream {
 public:
  DeadlineStream(socket_t sock, std::function<bool()> stopping)
      : sock_(sock), stopping_(std::move(stopping)) {}

  // Reads of the next request must be done by `deadline`.
  void StartRequest(Clock::time_point deadline) {
    read_deadline_ = deadline;
    write_started_ = false;
    timed_out_ = false;
    close_ = false;
    request_bytes_ = 0;
  }
  // The answer says Connection: close (httplib's own loop would go on reading).
  void CloseAfterResponse() { close_ = true; }
  bool close_after_response() const { return close_; }
  void SetWriteTimeout(double seconds) { write_timeout_ = seconds; }

  bool timed_out() const { return timed_out_; }
  size_t request_bytes() const { return request_bytes_; }
  bool buffered() const { return begin_ < end_; }

  enum class Wait { kReady, kClosed, kTimeout, kEvict, kStop };
  // Waits until the next request's first byte is here (or the peer closed), at most until
  // `deadline`; kEvict as soon as `evict()` says so. Once the server stops: kStop at once
  // between requests, after kStopGrace for a connection's first request (accepted before the
  // stop, its client is likely still writing it).
  Wait WaitForRequest(Clock::time_point deadline, const std::function<bool()>& evict, bool first) {
    std::optional<Clock::time_point> stop_seen;
    while (!buffered()) {
      if (stopping_()) {
        if (!first) return Wait::kStop;
        if (!stop_seen) stop_seen = Clock::now();
        if (Clock::now() - *stop_seen > kStopGrace) return Wait::kStop;
      }
      if (evict && evict()) return Wait::kEvict;
      const int ms = SliceUntil(deadline);
      if (ms < 0) return Wait::kTimeout;
      pollfd p{sock_, POLLIN, 0};
      const int r = poll(&p, 1, ms);
      if (r < 0 && errno != EINTR) return Wait::kClosed;
      if (r > 0) return (p.revents & (POLLIN | POLLHUP | POLLERR)) ? Wait::kReady : Wait::kClosed;
    }
    return Wait::kReady;
  }

  bool is_readable() const override {
    if (buffered()) return true;
    pollfd p{sock_, POLLIN, 0};
    return poll(&p, 1, 0) > 0;
  }

  bool is_writable() const override {
    pollfd p{sock_, POLLOUT, 0};
    return poll(&p, 1, kSliceMs) > 0;
  }

  ssize_t read(char* ptr, size_t size) override {
    if (size == 0) return 0;
    if (!buffered()) {
      const ssize_t n = Fill();
      if (n <= 0) return n;
    }
    const size_t n = std::min(size, end_ - begin_);
    std::memcpy(ptr, buffer_ + begin_, n);
    begin_ += n;
    return static_cast<ssize_t>(n);
  }

  // All of it or -1: httplib writes headers without checking for a short write.
  ssize_t write(const char* ptr, size_t size) override {
    if (!write_started_) {
      write_started_ = true;
      write_deadline_ = After(write_timeout_);
    }
    size_t done = 0;
    while (done < size) {
      const int ms = SliceUntil(write_deadline_);
      if (ms < 0) return -1;
      pollfd p{sock_, POLLOUT, 0};
      const int r = poll(&p, 1, ms);
      if (r < 0 && errno != EINTR) return -1;
      if (r <= 0) continue;
      const ssize_t n = send(sock_, ptr + done, size - done, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
        return -1;
      }
      done += static_cast<size_t>(n);
    }
    return static_cast<ssize_t>(size);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    if (getpeername(sock_, reinterpret_cast<sockaddr*>(&addr), &len) == 0) Describe(addr, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    if (getsockname(sock_, reinterpret_cast<sockaddr*>(&addr), &len) == 0) Describe(addr, ip, port);
  }
  socket_t socket() const override { return sock_; }

 private:
  // Milliseconds to wait now: a slice, less near the deadline, -1 once it has passed.
  static int SliceUntil(Clock::time_point deadline) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return -1;
    return static_cast<int>(std::min<long long>(left, kSliceMs));
  }

  ssize_t Fill() {
    begin_ = end_ = 0;
    // No stop check here: a request that has begun to arrive is read to its end (or its
    // deadline) and answered even while the server stops.
    while (true) {
      const int ms = SliceUntil(read_deadline_);
      if (ms < 0) {
        timed_out_ = true;
        return -1;
      }
      pollfd p{sock_, POLLIN, 0};
      const int r = poll(&p, 1, ms);
      if (r < 0 && errno != EINTR) return -1;
      if (r <= 0) continue;
      const ssize_t n = recv(sock_, buffer_, sizeof buffer_, MSG_DONTWAIT);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
        return -1;
      }
      end_ = static_cast<size_t>(n);
      request_bytes_ += end_;
      return n;
    }
  }

  static void Describe(const sockaddr_storage& addr, std::string& ip, int& port) {
    char text[INET6_ADDRSTRLEN] = {};
    if (addr.ss_family == AF_INET) {
      const auto* a = reinterpret_cast<const sockaddr_in*>(&addr);
      inet_ntop(AF_INET, &a->sin_addr, text, sizeof text);
      port = ntohs(a->sin_port);
    } else if (addr.ss_family == AF_INET6) {
      const auto* a = reinterpret_cast<const sockaddr_in6*>(&addr);
      inet_ntop(AF_INET6, &a->sin6_addr, text, sizeof text);
      port = ntohs(a->sin6_port);
    } else {
      port = 0;
    }
    ip = text;
  }

  socket_t sock_;
  std::function<bool()> stopping_;
  char buffer_[4096];
  size_t begin_ = 0, end_ = 0;
  Clock::time_point read_deadline_ = Clock::now();
  Clock::time_point write_deadline_ = Clock::now();
  double write_timeout_ = 10.0;
  bool write_started_ = false;
  bool timed_out_ = false;
  bool close_ = false;
  size_t request_bytes_ = 0;
};

thread_local DeadlineStream* t_stream = nullptr;

std::string Seconds(double s) { return fmt::format("{:g} s", s); }

// A whole canned answer on a socket nobody reads from any more (best effort, non-blocking).
void WriteCanned(socket_t sock, int status, const char* reason, const std::string& code,
                 const std::string& message, const char* extra_headers = "") {
  const std::string body =
      "{\"error\":{\"code\":\"" + code + "\",\"message\":\"" + message + "\"}}\n";
  const std::string response =
      "HTTP/1.1 " + std::to_string(status) + " " + reason +
      "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
      "\r\nConnection: close\r\n" + extra_headers + "\r\n" + body;
  [[maybe_unused]] const ssize_t n =
      send(sock, response.data(), response.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

// Reads what has arrived, so close() does not reset the connection before the answer is read.
void Drain(socket_t sock) {
  char buf[4096];
  for (int i = 0; i < 16; ++i) {
    if (recv(sock, buf, sizeof buf, MSG_DONTWAIT) <= 0) break;
  }
}

void CloseSocket(socket_t sock) {
  shutdown(sock, SHUT_WR);
  Drain(sock);
  close(sock);
}

}  // namespace

GuardedServer::GuardedServer(ConnectionOptions options, ConnectionCounters* counters)
    : options_(options),
      counters_(counters),
      high_water_(std::max(1, options.max_connections * 3 / 4)) {
  const size_t max = static_cast<size_t>(std::max(1, options_.max_connections));
  new_task_queue = [max] { return new ConnectionPool(max, kSpareThreads); };
  // For the Keep-Alive header httplib writes; the timeout itself is enforced here.
  set_keep_alive_timeout(static_cast<time_t>(std::ceil(options_.keep_alive_timeout)));
  set_keep_alive_max_count(options_.keep_alive_max_count);
  // An answer with Connection: close ends the connection: what the client sent after the
  // headers (a refused body, say) is never read as the next request.
  set_post_routing_handler([](const httplib::Request&, httplib::Response& res) {
    if (t_stream && res.get_header_value("Connection") == "close") t_stream->CloseAfterResponse();
  });
}

bool GuardedServer::SetListenBacklog(int backlog) {
  const socket_t sock = svr_sock_;
  // Linux lets listen() on a listening socket change its backlog.
  return sock != INVALID_SOCKET && ::listen(sock, backlog) == 0;
}

bool GuardedServer::RequestTimedOut() { return t_stream && t_stream->timed_out(); }

bool GuardedServer::UnderPressure() const { return counters_->open.load() >= high_water_; }

void GuardedServer::Refuse(socket_t sock) {
  ++counters_->refused;
  WriteCanned(sock, 503, "Service Unavailable", "unavailable",
              "this daemon serves at most " + std::to_string(options_.max_connections) +
                  " connections at once (--max-connections); retry shortly",
              "Retry-After: 1\r\n");
  CloseSocket(sock);
  // One line a second at most: a flood must not flood the log too.
  static std::atomic<int64_t> last_logged{0};
  const int64_t now =
      std::chrono::duration_cast<std::chrono::seconds>(Clock::now().time_since_epoch()).count();
  if (last_logged.exchange(now) != now) {
    spdlog::warn("refusing connections: {} open (--max-connections {})", counters_->open.load(),
                 options_.max_connections);
  }
}

bool GuardedServer::process_and_close_socket(socket_t sock) {
  if (t_refuse) {
    Refuse(sock);
    return true;
  }
  ++counters_->accepted;
  ++counters_->open;
  int yes = 1;
  setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);  // fails harmlessly on AF_UNIX

  DeadlineStream strm(sock, [this] { return Stopping(); });
  strm.SetWriteTimeout(options_.write_timeout);
  t_stream = &strm;
  bool ret = true;
  auto idle_since = Clock::now();
  const auto evict = [&] {
    return UnderPressure() &&
           Clock::now() - idle_since > std::chrono::duration<double>(kEvictAfter);
  };
  for (size_t served = 0; served < options_.keep_alive_max_count; ++served) {
    const bool first = served == 0;
    // A new connection gets read_timeout for its whole first request, from the accept.
    const auto first_deadline = After(options_.read_timeout);
    const DeadlineStream::Wait w =
        first ? strm.WaitForRequest(first_deadline, nullptr, true)
              : strm.WaitForRequest(After(options_.keep_alive_timeout), evict, false);
    if (w == DeadlineStream::Wait::kTimeout) {
      ++(first ? counters_->request_timeouts : counters_->idle_timeouts);
      if (first) {
        WriteCanned(
            sock, 408, "Request Timeout", "request_timeout",
            "no request arrived within " + Seconds(options_.read_timeout) + " (--read-timeout)");
      }
      break;
    }
    if (w == DeadlineStream::Wait::kEvict) ++counters_->evicted;
    if (w != DeadlineStream::Wait::kReady) break;
    strm.StartRequest(first ? first_deadline : After(options_.read_timeout));
    const bool last = served + 1 == options_.keep_alive_max_count || Stopping() || UnderPressure();
    bool closed = false;
    ret = process_request(strm, last, closed, nullptr);
    if (strm.timed_out()) {
      ++counters_->request_timeouts;
      // httplib answered a cut-off header block (400, turned into 408 by the error handler)
      // but not a cut-off request line: answer that one here.
      if (!ret) {
        WriteCanned(sock, 408, "Request Timeout", "request_timeout",
                    "the request did not arrive whole within " + Seconds(options_.read_timeout) +
                        " (--read-timeout)");
      }
      break;
    }
    if (!ret || closed || last || strm.close_after_response()) break;
    idle_since = Clock::now();
  }
  t_stream = nullptr;
  --counters_->open;
  CloseSocket(sock);
  return ret;
}

}  // namespace sindyrl
