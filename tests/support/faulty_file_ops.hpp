#pragma once
// The test double of store/file_ops.hpp: the real system calls, except that chosen ones fail
// (an errno, or a short write first), and that the process can kill itself (SIGKILL, nothing
// flushed) at any boundary. A boundary is a call that changes what a data directory holds or
// what of it is durable: a write, a sync, a truncation, a rename, a directory made or removed,
// a file created or unlinked. Header-only: unit, server and crash-child tests share it.

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <mutex>
#include <string>
#include <vector>

#include "store/file_ops.hpp"

namespace sindyrl_test {

enum class Op { kCreate, kWrite, kDataSync, kSync, kTruncate, kRename, kMkdir, kUnlink, kRmdir };

inline const char* OpName(Op op) {
  switch (op) {
    case Op::kCreate:
      return "create";
    case Op::kWrite:
      return "write";
    case Op::kDataSync:
      return "fdatasync";
    case Op::kSync:
      return "fsync";
    case Op::kTruncate:
      return "truncate";
    case Op::kRename:
      return "rename";
    case Op::kMkdir:
      return "mkdir";
    case Op::kUnlink:
      return "unlink";
    case Op::kRmdir:
      return "rmdir";
  }
  return "?";
}

// Fails matching calls: `skip` of them pass first, then `times` fail (-1: every one after).
struct Fault {
  Op op = Op::kWrite;
  int err = EIO;
  std::string path_part;  // "" matches every path (fd calls match the path the fd was opened as)
  int skip = 0;
  int times = 1;
  // kWrite: write this many bytes for real and return that count (a short write) before the
  // failing call; 0: fail at once.
  size_t short_bytes = 0;
  bool short_done = false;
};

inline Fault FaultOf(Op op, int err = EIO, std::string path_part = "", int skip = 0, int times = 1,
                     size_t short_bytes = 0) {
  Fault f;
  f.op = op;
  f.err = err;
  f.path_part = std::move(path_part);
  f.skip = skip;
  f.times = times;
  f.short_bytes = short_bytes;
  return f;
}

class FaultyFileOps : public sindyrl::FileOps {
 public:
  enum class Kill { kNone, kAfter, kTornWrite };

  void Add(Fault f) {
    std::lock_guard lock(mu_);
    faults_.push_back(std::move(f));
  }
  void Clear() {
    std::lock_guard lock(mu_);
    faults_.clear();
  }
  // SIGKILLs the process right after boundary `n` (1-based) returns; kTornWrite: when that
  // boundary is a write, only the first half of its bytes are written before the kill.
  void KillAt(int n, Kill how) {
    kill_at_ = n;
    kill_how_ = how;
  }
  // Boundary `n` (1-based, counted from now) fails with `err` instead of running.
  void FailAt(int n, int err) {
    fail_at_ = boundaries_ + n;
    fail_err_ = err;
  }
  int boundaries() const { return boundaries_; }
  // Whether a fault has failed a call yet.
  bool Fired() const { return fired_ > 0; }
  // One line per boundary ("write sessions/x/log-0.bin"), when tracing.
  bool trace = false;
  std::vector<std::string> log;

  int Open(const std::string& path, int flags, mode_t mode) override {
    const bool creates = (flags & O_CREAT) != 0;
    if (creates && Failing(Op::kCreate, path)) return -1;
    const int fd = FileOps::Open(path, flags, mode);
    if (fd >= 0) {
      std::lock_guard lock(mu_);
      if (static_cast<size_t>(fd) >= paths_.size()) paths_.resize(static_cast<size_t>(fd) + 1);
      paths_[static_cast<size_t>(fd)] = path;
    }
    if (creates) Boundary(Op::kCreate, path);
    return fd;
  }
  ssize_t Write(int fd, const void* data, size_t size, off_t offset) override {
    const std::string path = PathOf(fd);
    size_t short_bytes = 0;
    if (Failing(Op::kWrite, path, &short_bytes)) return -1;
    if (short_bytes > 0 && short_bytes < size) size = short_bytes;
    if (kill_how_ == Kill::kTornWrite && boundaries_ + 1 == kill_at_ && size > 1) {
      (void)FileOps::Write(fd, data, size / 2, offset);
      raise(SIGKILL);
    }
    const ssize_t n = FileOps::Write(fd, data, size, offset);
    Boundary(Op::kWrite, path);
    return n;
  }
  int DataSync(int fd) override {
    return Call(Op::kDataSync, PathOf(fd), [&] { return FileOps::DataSync(fd); });
  }
  int Sync(int fd) override {
    return Call(Op::kSync, PathOf(fd), [&] { return FileOps::Sync(fd); });
  }
  int Truncate(int fd, off_t size) override {
    return Call(Op::kTruncate, PathOf(fd), [&] { return FileOps::Truncate(fd, size); });
  }
  int Rename(const std::string& from, const std::string& to) override {
    return Call(Op::kRename, from, [&] { return FileOps::Rename(from, to); });
  }
  int MakeDirectory(const std::string& path, mode_t mode) override {
    return Call(Op::kMkdir, path, [&] { return FileOps::MakeDirectory(path, mode); });
  }
  int Unlink(const std::string& path) override {
    return Call(Op::kUnlink, path, [&] { return FileOps::Unlink(path); });
  }
  int RemoveDirectory(const std::string& path) override {
    return Call(Op::kRmdir, path, [&] { return FileOps::RemoveDirectory(path); });
  }

 private:
  template <typename F>
  int Call(Op op, const std::string& path, F real) {
    if (Failing(op, path)) return -1;
    const int rc = real();
    const int err = errno;
    Boundary(op, path);
    errno = err;
    return rc;
  }

  std::string PathOf(int fd) {
    std::lock_guard lock(mu_);
    return fd >= 0 && static_cast<size_t>(fd) < paths_.size() ? paths_[static_cast<size_t>(fd)]
                                                              : std::string();
  }

  // Whether this call fails (errno set); *short_bytes: a short write to make instead.
  bool Failing(Op op, const std::string& path, size_t* short_bytes = nullptr) {
    if (fail_at_ > 0 && boundaries_ + 1 == fail_at_) {
      ++boundaries_;  // a failed call is a boundary passed too: FailAt(n) fails exactly one
      fail_at_ = 0;
      ++fired_;
      if (trace) {
        std::lock_guard lock(mu_);
        log.push_back(std::string("FAILED ") + OpName(op) + " " + path);
      }
      errno = fail_err_;
      return true;
    }
    std::lock_guard lock(mu_);
    for (Fault& f : faults_) {
      if (f.op != op || f.times == 0) continue;
      if (!f.path_part.empty() && path.find(f.path_part) == std::string::npos) continue;
      if (f.skip > 0) {
        --f.skip;
        continue;
      }
      if (op == Op::kWrite && f.short_bytes > 0 && !f.short_done && short_bytes) {
        f.short_done = true;
        *short_bytes = f.short_bytes;
        return false;
      }
      if (f.times > 0) --f.times;
      ++fired_;
      errno = f.err;
      return true;
    }
    return false;
  }

  void Boundary(Op op, const std::string& path) {
    const int n = ++boundaries_;
    if (trace) {
      std::lock_guard lock(mu_);
      log.push_back(std::string(OpName(op)) + " " + path);
    }
    if (kill_how_ != Kill::kNone && n == kill_at_) raise(SIGKILL);
  }

  std::mutex mu_;
  std::vector<Fault> faults_;
  std::vector<std::string> paths_;  // by descriptor
  std::atomic<int> boundaries_{0};
  int kill_at_ = 0;
  Kill kill_how_ = Kill::kNone;
  std::atomic<int> fired_{0};
  int fail_at_ = 0;
  int fail_err_ = EIO;
};

}  // namespace sindyrl_test
