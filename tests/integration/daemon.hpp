#pragma once
// Test fixture: starts the real sindyrld (SINDYRLD_PATH) on a free loopback port
// (--port 0 --port-file), waits until it accepts connections, talks to it with an httplib
// client (tcp_nodelay, keep-alive), and kills it at the end.

#include <httplib.h>
#include <signal.h>
#include <sys/types.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace sindyrl_test {

using nlohmann::json;

struct Reply {
  int status = 0;  // 0: no HTTP answer (connection error)
  std::string text;
  json body;  // parsed text (discarded when not JSON)
  httplib::Headers headers;
  std::string Header(const std::string& key) const;
  // body.error.code / .message, or "" when absent.
  std::string Code() const;
  std::string Message() const;
};

// A child process with its stderr in a temporary directory.
class Process {
 public:
  explicit Process(const std::vector<std::string>& args, const std::string& dir);
  ~Process();
  pid_t pid() const { return pid_; }
  // Sends sig and waits up to timeout_s for the exit; returns the exit status
  // (128 + signal when killed by a signal, -1 when it did not exit in time).
  int Stop(int sig = SIGTERM, double timeout_s = 10.0);
  // Waits up to timeout_s; the exit status as for Stop, -1 if still running.
  int Wait(double timeout_s);
  bool running();

 private:
  pid_t pid_ = -1;
  int status_ = -1;
};

class Daemon {
 public:
  explicit Daemon(std::vector<std::string> extra_args = {});
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  int port() const { return port_; }
  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  Process& process() { return *process_; }
  std::string log() const;  // the daemon's stderr so far

  Reply Get(const std::string& path);
  Reply Delete(const std::string& path);
  Reply Post(const std::string& path, const json& body);
  Reply PostText(const std::string& path, const std::string& text,
                 const std::string& content_type = "application/json");
  Reply Send(const std::string& method, const std::string& path, const std::string& text = "",
             const httplib::Headers& headers = {});

  // POST /v1/sessions; REQUIREs 201 and returns the id.
  std::string CreateSession(const json& config);

 private:
  std::string dir_;
  int port_ = 0;
  Process* process_ = nullptr;
  httplib::Client* client_ = nullptr;
};

// A temporary directory, removed with its files at destruction.
std::string MakeTempDir();
void RemoveDir(const std::string& dir);
std::string ReadFile(const std::string& path);

// The value of an unlabelled or fully labelled sample line of a /metrics exposition
// ("name{...} v"), or -1 when the series is not there.
double MetricValue(const std::string& text, const std::string& series);

// A small valid session: states p, v; action u in [-1, 1]; linear library (degree 1);
// manual refits only.
json LinearConfig();
// Transitions of ṗ = v, v̇ = u made by exact Euler steps, so forward differences give the
// derivative exactly: a fit must recover it.
json EulerTransitions(int n, double dt, unsigned seed, double t0 = 0.0);

// Raw TCP: sends `request` bytes to 127.0.0.1:port, reads until the peer closes (or the
// timeout), returns everything received.
std::string RawExchange(int port, const std::string& request, double timeout_s = 3.0);
// Runs sindyrld with `args` (after the binary) to completion, in a temporary directory;
// returns its exit status and puts what it printed in *output.
int RunDaemonToExit(const std::vector<std::string>& args, std::string* output);
// A blocking TCP socket connected to 127.0.0.1:port (REQUIREs success).
int ConnectLoopback(int port);
// What arrives on fd within timeout_s, until the peer closes.
std::string ReadUntilClosed(int fd, double timeout_s);

}  // namespace sindyrl_test
