#include "daemon.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace sindyrl_test {
namespace {

using Clock = std::chrono::steady_clock;

// The daemon closes connections whose body it refuses; a client still writing must get EPIPE,
// not die of SIGPIPE.
const bool kSigpipeIgnored = [] {
  signal(SIGPIPE, SIG_IGN);
  return true;
}();

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

int ExitStatus(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

Reply ToReply(const httplib::Result& result) {
  Reply r;
  if (!result) return r;
  r.status = result->status;
  r.text = result->body;
  r.headers = result->headers;
  r.body = json::parse(r.text, nullptr, false);
  return r;
}

}  // namespace

std::string Reply::Header(const std::string& key) const {
  const auto it = headers.find(key);
  return it == headers.end() ? "" : it->second;
}

std::string Reply::Code() const {
  if (!body.is_object() || !body.contains("error")) return "";
  return body["error"].value("code", "");
}

std::string Reply::Message() const {
  if (!body.is_object() || !body.contains("error")) return "";
  return body["error"].value("message", "");
}

std::string MakeTempDir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "sindyrld-test-XXXXXX").string();
  REQUIRE(mkdtemp(tmpl.data()) != nullptr);
  return tmpl;
}

void RemoveDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double MetricValue(const std::string& text, const std::string& series) {
  const size_t at = text.find("\n" + series + " ");
  if (at == std::string::npos) return -1;
  return std::stod(text.substr(at + series.size() + 2));
}

Process::Process(const std::vector<std::string>& args, const std::string& dir) {
  const std::string log = dir + "/stderr.log";
  pid_ = fork();
  REQUIRE(pid_ >= 0);
  if (pid_ == 0) {
    // The daemon dies with the test process, even if the test crashes.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
}

Process::~Process() {
  if (running()) Stop(SIGKILL, 5.0);
}

bool Process::running() { return Wait(0.0) == -1 && status_ == -1; }

int Process::Wait(double timeout_s) {
  if (status_ != -1) return status_;
  const auto start = Clock::now();
  while (true) {
    int status = 0;
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      status_ = ExitStatus(status);
      return status_;
    }
    if (SecondsSince(start) >= timeout_s) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

int Process::Stop(int sig, double timeout_s) {
  if (status_ != -1) return status_;
  kill(pid_, sig);
  const int status = Wait(timeout_s);
  if (status == -1) {
    kill(pid_, SIGKILL);
    Wait(5.0);
    return -1;
  }
  return status;
}

Daemon::Daemon(std::vector<std::string> extra_args) : dir_(MakeTempDir()) {
  const std::string port_file = dir_ + "/port";
  // Defaults, each dropped when extra_args give it (CLI11 refuses a repeated option).
  const std::vector<std::pair<std::string, std::string>> defaults = {
      {"--host", "127.0.0.1"}, {"--threads", "4"}, {"--log-level", "info"}};
  std::vector<std::string> args = {SINDYRLD_PATH, "--port", "0", "--port-file", port_file};
  for (const auto& [option, value] : defaults) {
    if (std::find(extra_args.begin(), extra_args.end(), option) == extra_args.end()) {
      args.push_back(option);
      args.push_back(value);
    }
  }
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  process_ = new Process(args, dir_);
  const auto start = Clock::now();
  while (true) {
    const std::string text = ReadFile(port_file);
    if (!text.empty()) {
      REQUIRE(text.back() == '\n');
      port_ = std::stoi(text);
      break;
    }
    if (!process_->running() || SecondsSince(start) > 10.0) {
      FAIL("sindyrld did not start: " << log());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  REQUIRE(port_ > 0);
  client_ = new httplib::Client("127.0.0.1", port_);
  client_->set_tcp_nodelay(true);
  client_->set_keep_alive(true);
  client_->set_connection_timeout(5);
  client_->set_read_timeout(30);
}

Daemon::~Daemon() {
  delete client_;
  delete process_;  // SIGKILL if still running
  RemoveDir(dir_);
}

std::string Daemon::log() const { return ReadFile(dir_ + "/stderr.log"); }

Reply Daemon::Send(const std::string& method, const std::string& path, const std::string& text,
                   const httplib::Headers& headers) {
  httplib::Request req;
  req.method = method;
  req.path = path;
  req.headers = headers;
  req.body = text;
  if (!text.empty() && !req.has_header("Content-Type")) {
    req.set_header("Content-Type", "application/json");
  }
  return ToReply(client_->send(req));
}

Reply Daemon::Get(const std::string& path) { return ToReply(client_->Get(path)); }

Reply Daemon::Delete(const std::string& path) { return ToReply(client_->Delete(path)); }

Reply Daemon::Post(const std::string& path, const json& body) {
  return PostText(path, body.dump());
}

Reply Daemon::PostText(const std::string& path, const std::string& text,
                       const std::string& content_type) {
  return ToReply(client_->Post(path, text, content_type));
}

std::string Daemon::CreateSession(const json& config) {
  const Reply r = Post("/v1/sessions", config);
  INFO(r.text);
  REQUIRE(r.status == 201);
  REQUIRE(r.body["id"].is_string());
  return r.body["id"].get<std::string>();
}

json LinearConfig() {
  return json::parse(R"({
    "name": "linear",
    "state_names": ["p", "v"],
    "action_names": ["u"],
    "dt": 0.1,
    "action_bounds": {"low": [-1], "high": [1]},
    "model": {"kind": "sindy", "library": {"polynomial_degree": 1},
              "optimizer": {"threshold": 0.05, "alpha": 1e-6}},
    "refit": {"every": 0, "window": 0, "min_samples": 0},
    "planner": {"kind": "random_shooting", "horizon": 10, "population": 64, "seed": 3},
    "cost": {"terms": [{"state": "p", "target": 0.5, "weight": 1.0},
                       {"action": "u", "weight": 0.01}]}
  })");
}

json EulerTransitions(int n, double dt, unsigned seed, double t0) {
  // A 64-bit LCG: the same draws on every standard library.
  uint64_t s = seed * 6364136223846793005ULL + 1442695040888963407ULL;
  const auto uniform = [&s] {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(s >> 11) * 0x1.0p-53 * 2.0 - 1.0;
  };
  json list = json::array();
  for (int i = 0; i < n; ++i) {
    const double p = uniform(), v = uniform(), u = uniform();
    list.push_back(
        {{"x", {p, v}}, {"u", {u}}, {"x_next", {p + dt * v, v + dt * u}}, {"t", t0 + i * dt}});
  }
  return {{"transitions", list}};
}

int RunDaemonToExit(const std::vector<std::string>& args, std::string* output) {
  const std::string dir = MakeTempDir();
  std::vector<std::string> full = {SINDYRLD_PATH};
  full.insert(full.end(), args.begin(), args.end());
  int status = -1;
  {
    Process p(full, dir);
    status = p.Wait(10.0);
  }
  *output = ReadFile(dir + "/stderr.log");
  RemoveDir(dir);
  return status;
}

int ConnectLoopback(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  REQUIRE(fd >= 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  REQUIRE(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0);
  return fd;
}

std::string ReadUntilClosed(int fd, double timeout_s) {
  std::string received;
  const auto start = Clock::now();
  char buf[4096];
  while (SecondsSince(start) < timeout_s) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 20) <= 0) continue;
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    received.append(buf, static_cast<size_t>(n));
  }
  return received;
}

std::string RawExchange(int port, const std::string& request, double timeout_s) {
  const int fd = ConnectLoopback(port);
  size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<size_t>(n);
  }
  std::string received = ReadUntilClosed(fd, timeout_s);
  close(fd);
  return received;
}

}  // namespace sindyrl_test
