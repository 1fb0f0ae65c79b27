#pragma once
// The file-system calls that change a data directory (RecordLog, atomic files, the session
// store's directories), behind one small class, so that a test can fail any one of them on
// demand (EIO from fsync, a short write, a failed rename or directory sync: what a real disk
// will not produce when asked) or stop the process at any of them (tests/server/crash_child).
// The daemon uses SystemFileOps(): one virtual call in front of each system call, nothing
// else; a system call costs hundreds of times as much, and there is no switch to set by
// accident in production.
//
// Each member returns what its system call returns: -1 with errno set on failure. Reads,
// stat and directory listings are not here: they change nothing and start-up does them.

#include <sys/types.h>

#include <cstddef>
#include <string>

namespace sindyrl {

class FileOps {
 public:
  virtual ~FileOps() = default;
  virtual int Open(const std::string& path, int flags, mode_t mode);
  // pwrite: at `offset`, whatever the descriptor's position.
  virtual ssize_t Write(int fd, const void* data, size_t size, off_t offset);
  virtual int DataSync(int fd);  // fdatasync: a log's appended records
  virtual int Sync(int fd);      // fsync: a file about to be renamed into place, a directory
  virtual int Truncate(int fd, off_t size);
  virtual int Close(int fd);
  virtual int Rename(const std::string& from, const std::string& to);
  virtual int MakeDirectory(const std::string& path, mode_t mode);
  virtual int Unlink(const std::string& path);
  virtual int RemoveDirectory(const std::string& path);  // an empty one
};

// The real system calls (a process-wide instance).
FileOps& SystemFileOps();

// Removes `path` and everything under it through `ops`; an absent path is success. On
// failure returns the first errno (what could be removed is gone).
int RemoveTree(FileOps& ops, const std::string& path);

}  // namespace sindyrl
