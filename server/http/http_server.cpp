#include "http/http_server.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "http/connection.hpp"
#include "spdlog/spdlog.h"

namespace sindyrl {
namespace {

using Clock = std::chrono::steady_clock;

// ---------------------------------------------------------------------------------------------
// Threads for connections: one per running job, made on demand; idle ones wait for the next
// job, and those beyond `spare` exit after `idle_exit` seconds.
class ThreadPool {
 public:
  ThreadPool(size_t spare, double idle_exit) : spare_(spare), idle_exit_(idle_exit) {}
  ~ThreadPool() { Shutdown(); }

  void Start() {
    std::lock_guard lock(mu_);
    for (size_t i = 0; i < spare_; ++i) Spawn();
  }

  void Run(std::function<void()> job) {
    std::vector<std::thread> exited;
    {
      std::lock_guard lock(mu_);
      jobs_.push_back(std::move(job));
      if (jobs_.size() > idle_) {
        Spawn();
      } else {
        cv_.notify_one();
      }
      exited.swap(exited_);
    }
    for (auto& t : exited) t.join();
  }

  // Runs the queued jobs to their end, then joins every thread.
  void Shutdown() {
    {
      std::lock_guard lock(mu_);
      shutdown_ = true;
    }
    cv_.notify_all();
    while (true) {
      std::vector<std::thread> joinable;
      {
        std::unique_lock lock(mu_);
        for (auto& [id, t] : threads_) joinable.push_back(std::move(t));
        threads_.clear();
        for (auto& t : exited_) joinable.push_back(std::move(t));
        exited_.clear();
      }
      if (joinable.empty()) break;
      for (auto& t : joinable) t.join();
    }
  }

 private:
  // Under mu_.
  void Spawn() {
    const uint64_t id = next_id_++;
    ++live_;
    threads_.emplace(id, std::thread([this, id] { Work(id); }));
  }

  void Work(uint64_t id) {
    std::unique_lock lock(mu_);
    while (true) {
      ++idle_;
      const bool woken = cv_.wait_for(lock, std::chrono::duration<double>(idle_exit_),
                                      [this] { return !jobs_.empty() || shutdown_; });
      --idle_;
      if (jobs_.empty()) {
        if (shutdown_) break;
        if (!woken && live_ > spare_) break;  // idle too long, and not one of the spares
        continue;
      }
      std::function<void()> job = std::move(jobs_.front());
      jobs_.pop_front();
      lock.unlock();
      job();
      job = nullptr;  // what it holds goes before the lock is taken again
      lock.lock();
    }
    --live_;
    // Joined by the next Run() or by Shutdown() (a thread cannot join itself). Under
    // shutdown, Shutdown() may already have taken this thread's handle.
    if (auto it = threads_.find(id); it != threads_.end()) {
      exited_.push_back(std::move(it->second));
      threads_.erase(it);
    }
  }

  const size_t spare_;
  const double idle_exit_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  std::map<uint64_t, std::thread> threads_;
  std::vector<std::thread> exited_;
  uint64_t next_id_ = 0;
  size_t live_ = 0;
  size_t idle_ = 0;
  bool shutdown_ = false;
};

std::string AddressOf(const sockaddr_storage& addr) {
  char text[INET6_ADDRSTRLEN] = {};
  if (addr.ss_family == AF_INET) {
    inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(&addr)->sin_addr, text, sizeof text);
  } else if (addr.ss_family == AF_INET6) {
    inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6*>(&addr)->sin6_addr, text,
              sizeof text);
  }
  return text;
}

// One warning a second at most: a flood must not flood the log too.
void WarnRarely(std::atomic<int64_t>& last, const std::string& message) {
  const int64_t now =
      std::chrono::duration_cast<std::chrono::seconds>(Clock::now().time_since_epoch()).count();
  if (last.exchange(now) != now) spdlog::warn("{}", message);
}

}  // namespace

Issue HttpServerOptions::Validate() const {
  if (port < 0 || port > 65535) {
    return FieldIssue{"port", "must be from 0 to 65535, not " + std::to_string(port), false};
  }
  if (max_connections < 1) return FieldIssue{"max_connections", "must be at least 1"};
  if (max_connections_per_address < 1) {
    return FieldIssue{"max_connections_per_address", "must be at least 1"};
  }
  // One sentence for the three (field "": about the options as a whole).
  if (!(read_timeout > 0) || !(keep_alive_timeout > 0) || !(write_timeout > 0)) {
    return FieldIssue{"", "the read, keep-alive and write timeouts must be positive"};
  }
  if (max_requests_per_connection < 1) {
    return FieldIssue{"max_requests_per_connection", "must be at least 1"};
  }
  if (!(thread_idle_exit > 0)) return FieldIssue{"thread_idle_exit", "must be positive"};
  if (parser.max_target_bytes < 1 || parser.max_header_bytes < 1 || parser.max_headers < 1) {
    return FieldIssue{"", "the parser limits must be positive"};
  }
  return std::nullopt;
}

struct HttpServer::Impl {
  Impl(HttpServerOptions o, HttpHandler* h, ConnectionCounters* c)
      : options(std::move(o)),
        handler(h),
        counters(c),
        high_water(std::max(1, options.max_connections * 3 / 4)),
        pool(options.spare_threads, options.thread_idle_exit) {
    env.options = &options;
    env.handler = handler;
    env.counters = counters;
    env.stopping = [this] { return stopping.load(); };
    env.under_pressure = [this] { return counters->open.load() >= high_water; };
  }

  // False when no connection was waiting.
  bool Accept();
  void Refuse(int fd, bool per_address);

  HttpServerOptions options;
  HttpHandler* handler;
  ConnectionCounters* counters;
  const int high_water;
  ConnectionEnv env;
  ThreadPool pool;
  int listen_fd = -1;
  int wake_fd = -1;
  std::atomic<bool> stopping{false};
  std::mutex listen_mu;  // Listen() against a second Listen()
  std::mutex address_mu;
  std::map<std::string, int> per_address;  // open connections by client address
  std::atomic<int64_t> last_refusal_log{0};
};

HttpServer::HttpServer(HttpServerOptions options, HttpHandler* handler,
                       ConnectionCounters* counters) {
  if (const Issue issue = options.Validate()) throw std::invalid_argument(issue->Sentence());
  impl_ = std::make_unique<Impl>(std::move(options), handler, counters);
  impl_->wake_fd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (impl_->wake_fd < 0) throw std::runtime_error("eventfd: " + std::string(strerror(errno)));
}

HttpServer::~HttpServer() {
  Stop();
  { std::lock_guard lock(impl_->listen_mu); }  // a running Listen() has returned
  impl_->pool.Shutdown();
  if (impl_->listen_fd >= 0) close(impl_->listen_fd);
  close(impl_->wake_fd);
}

int HttpServer::Bind() {
  const HttpServerOptions& o = impl_->options;
  const std::string where = o.host + ":" + std::to_string(o.port);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string port = std::to_string(o.port);
  if (const int rc = getaddrinfo(o.host.c_str(), port.c_str(), &hints, &found); rc != 0) {
    throw std::runtime_error("cannot bind " + where + ": " + gai_strerror(rc));
  }
  int err = 0;
  int fd = -1;
  for (addrinfo* a = found; a && fd < 0; a = a->ai_next) {
    fd = socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) {
      err = errno;
      continue;
    }
    // SO_REUSEADDR only (restarts while old connections are in TIME_WAIT). Never
    // SO_REUSEPORT: with it a second daemon on the same port binds silently and shares the
    // traffic.
    const int yes = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    // Backlog: a burst of connections arriving while the listener is busy is not dropped.
    if (bind(fd, a->ai_addr, a->ai_addrlen) != 0 ||
        listen(fd, std::max(128, o.max_connections)) != 0) {
      err = errno;
      close(fd);
      fd = -1;
    }
  }
  freeaddrinfo(found);
  if (fd < 0) {
    throw std::runtime_error("cannot bind " + where +
                             (err ? ": " + std::string(strerror(err)) : ""));
  }
  sockaddr_storage bound{};
  socklen_t len = sizeof bound;
  getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &len);
  impl_->listen_fd = fd;
  if (bound.ss_family == AF_INET) return ntohs(reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
  return ntohs(reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port);
}

void HttpServer::Impl::Refuse(int fd, bool per_address_cap) {
  const std::string message =
      per_address_cap
          ? "this daemon serves at most " + std::to_string(options.max_connections_per_address) +
                " connections from one address at once (--max-connections-per-address); retry "
                "shortly"
          : "this daemon serves at most " + std::to_string(options.max_connections) +
                " connections at once (--max-connections); retry shortly";
  // Counted before the answer: whoever reads the answer may read the counter next.
  ++(per_address_cap ? counters->refused_per_address : counters->refused);
  HttpResponse r = ErrorResponse(503, "unavailable", message);
  r.headers.emplace_back("Retry-After", "1");
  RefuseConnection(fd, r);
  if (per_address_cap) {
    WarnRarely(last_refusal_log, "refusing connections from one address: " +
                                     std::to_string(options.max_connections_per_address) +
                                     " open (--max-connections-per-address)");
  } else {
    WarnRarely(last_refusal_log, "refusing connections: " + std::to_string(counters->open.load()) +
                                     " open (--max-connections " +
                                     std::to_string(options.max_connections) + ")");
  }
}

bool HttpServer::Impl::Accept() {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  const int fd = accept4(listen_fd, reinterpret_cast<sockaddr*>(&addr), &len, SOCK_CLOEXEC);
  if (fd < 0) {
    // Out of descriptors or memory: the connection stays queued; wait a little rather than
    // spin on a socket that stays readable.
    if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) {
      WarnRarely(last_refusal_log, std::string("cannot accept a connection: ") + strerror(errno));
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;  // none waiting, or the client went
  }
  const Clock::time_point accepted = Clock::now();
  const std::string peer = AddressOf(addr);
  if (counters->open.load() >= options.max_connections) {
    Refuse(fd, false);
    return true;
  }
  {
    std::lock_guard lock(address_mu);
    int& n = per_address[peer];
    if (n >= options.max_connections_per_address) {
      Refuse(fd, true);
      return true;
    }
    ++n;
  }
  ++counters->accepted;
  ++counters->open;
  const int yes = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  pool.Run([this, fd, peer, accepted] {
    ServeConnection(fd, peer, accepted, env);
    --counters->open;
    std::lock_guard lock(address_mu);
    if (--per_address[peer] <= 0) per_address.erase(peer);
  });
  return true;
}

bool HttpServer::Listen() {
  std::lock_guard lock(impl_->listen_mu);
  Impl& s = *impl_;
  if (s.listen_fd < 0) return false;
  s.pool.Start();
  bool ok = true;
  while (!s.stopping) {
    pollfd p[2] = {{s.listen_fd, POLLIN, 0}, {s.wake_fd, POLLIN, 0}};
    const int r = poll(p, 2, 1000);
    if (r < 0) {
      if (errno == EINTR) continue;
      spdlog::error("poll on the listening socket: {}", strerror(errno));
      ok = false;
      break;
    }
    if (r > 0 && (p[0].revents & (POLLERR | POLLNVAL))) {
      spdlog::error("the listening socket failed");
      ok = false;
      break;
    }
    // A burst is accepted at once, up to a bound so that a wake-up is not starved.
    for (int i = 0; i < 64 && r > 0 && (p[0].revents & POLLIN) && !s.stopping; ++i) {
      if (!s.Accept()) break;
    }
  }
  // New connections are refused from here on; the open ones finish.
  close(s.listen_fd);
  s.listen_fd = -1;
  s.stopping = true;
  s.pool.Shutdown();
  return ok;
}

void HttpServer::Stop() {
  impl_->stopping = true;
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = write(impl_->wake_fd, &one, sizeof one);
}

}  // namespace sindyrl
