#include "daemon.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "http_client.hpp"

namespace sindyrl {

namespace fs = std::filesystem;

namespace {

bool IsExecutable(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

// Waits up to timeout_ms for the child; returns true (and sets *status) if it exited.
bool WaitFor(pid_t pid, int timeout_ms, int* status) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    const pid_t r = ::waitpid(pid, status, WNOHANG);
    if (r == pid || r < 0) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

std::string DescribeStatus(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "was killed by signal " + std::to_string(WTERMSIG(status));
  return "stopped";
}

}  // namespace

std::string FindDaemonBinary() {
  std::vector<std::string> looked;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path p = (self.parent_path() / ".." / "server" / "sindyrld").lexically_normal();
    if (IsExecutable(p)) return p.string();
    looked.push_back(p.string());
  }
  if (const char* env = std::getenv("SINDYRLD"); env && *env) {
    if (IsExecutable(env)) return env;
    looked.push_back(std::string("$SINDYRLD=") + env);
  } else {
    looked.push_back("$SINDYRLD (unset)");
  }
  if (const char* path = std::getenv("PATH")) {
    std::stringstream dirs(path);
    std::string dir;
    while (std::getline(dirs, dir, ':')) {
      if (dir.empty()) continue;
      const fs::path p = fs::path(dir) / "sindyrld";
      if (IsExecutable(p)) return p.string();
    }
  }
  looked.push_back("PATH");
  std::string where;
  for (const auto& l : looked) where += (where.empty() ? "" : ", ") + l;
  throw std::runtime_error("cannot find the sindyrld binary (looked at " + where +
                           "); give --server URL or set SINDYRLD");
}

std::unique_ptr<EmbeddedDaemon> EmbeddedDaemon::Start(const std::string& binary) {
  char tmpl[] = "/tmp/sindyrl-XXXXXX";
  if (!::mkdtemp(tmpl)) throw std::runtime_error("cannot create a temporary directory in /tmp");
  const fs::path dir = tmpl;
  const std::string port_file = (dir / "port").string();
  auto cleanup = [&] {
    std::error_code ec;
    fs::remove_all(dir, ec);
  };

  std::vector<std::string> args = {binary,    "--port",      "0",   "--port-file",
                                   port_file, "--log-level", "warn"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();

  const pid_t pid = ::fork();
  if (pid < 0) {
    cleanup();
    throw std::runtime_error("cannot start sindyrld: fork failed");
  }
  if (pid == 0) {
    // Child: only async-signal-safe calls. The daemon's logs go to our stderr, never stdout.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(2, 1);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }

  // Wait for the port file (written by the daemon once it listens).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  int port = 0;
  int status = 0;
  while (port == 0) {
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      cleanup();
      throw std::runtime_error("sindyrld (" + binary + ") " + DescribeStatus(status) +
                               " before it wrote its port file");
    }
    std::ifstream in(port_file);
    int p = 0;
    if (in >> p && p > 0 && p < 65536) {
      port = p;
      break;
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      cleanup();
      throw std::runtime_error("sindyrld (" + binary + ") wrote no port file within 15 s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  cleanup();
  std::unique_ptr<EmbeddedDaemon> daemon(new EmbeddedDaemon(pid, port));

  // The port file may precede readiness by a moment; ask /healthz.
  HttpClient http(daemon->url());
  for (int attempt = 0;; ++attempt) {
    try {
      const auto body = http.Get("/healthz");
      if (body.is_object() && body.value("status", "") == "ok") break;
      throw std::runtime_error("sindyrld /healthz answered " + body.dump());
    } catch (const ApiError& e) {
      if (attempt >= 200)
        throw std::runtime_error(std::string("sindyrld is not healthy: ") + e.what());
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  return daemon;
}

int EmbeddedDaemon::Stop() {
  if (stopped_) return status_;
  stopped_ = true;
  ::kill(pid_, SIGTERM);
  if (!WaitFor(pid_, 5000, &status_)) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status_, 0);
  }
  return status_;
}

EmbeddedDaemon::~EmbeddedDaemon() { Stop(); }

}  // namespace sindyrl
