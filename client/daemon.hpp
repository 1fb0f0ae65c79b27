#pragma once
// The embedded default: without --server the client starts a sindyrld of its own on an
// ephemeral loopback port and stops it when done (also on error: the destructor, and
// PR_SET_PDEATHSIG should the client itself die).

#include <sys/types.h>

#include <memory>
#include <string>

namespace sindyrl {

// ../server/sindyrld relative to this executable (the build tree), else $SINDYRLD, else
// sindyrld on PATH. Throws std::runtime_error listing where it looked.
std::string FindDaemonBinary();

class EmbeddedDaemon {
 public:
  // Starts `binary --port 0 --port-file TMP --log-level warn`, waits for the port file and a
  // healthy /healthz. Throws std::runtime_error when it exits or stays silent.
  static std::unique_ptr<EmbeddedDaemon> Start(const std::string& binary);
  ~EmbeddedDaemon();
  EmbeddedDaemon(const EmbeddedDaemon&) = delete;
  EmbeddedDaemon& operator=(const EmbeddedDaemon&) = delete;

  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  // SIGTERM, then wait (SIGKILL after 5 s). Returns the exit status; idempotent.
  int Stop();

 private:
  EmbeddedDaemon(pid_t pid, int port) : pid_(pid), port_(port) {}
  pid_t pid_;
  int port_;
  bool stopped_ = false;
  int status_ = 0;
};

}  // namespace sindyrl
