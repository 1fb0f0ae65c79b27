#include "store/file_ops.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <vector>

namespace sindyrl {

int FileOps::Open(const std::string& path, int flags, mode_t mode) {
  int fd;
  do {
    fd = ::open(path.c_str(), flags, mode);
  } while (fd < 0 && errno == EINTR);
  return fd;
}

ssize_t FileOps::Write(int fd, const void* data, size_t size, off_t offset) {
  return ::pwrite(fd, data, size, offset);
}

int FileOps::DataSync(int fd) { return ::fdatasync(fd); }
int FileOps::Sync(int fd) { return ::fsync(fd); }
int FileOps::Truncate(int fd, off_t size) { return ::ftruncate(fd, size); }
int FileOps::Close(int fd) { return ::close(fd); }

int FileOps::Rename(const std::string& from, const std::string& to) {
  return std::rename(from.c_str(), to.c_str());
}

int FileOps::MakeDirectory(const std::string& path, mode_t mode) {
  return ::mkdir(path.c_str(), mode);
}

int FileOps::Unlink(const std::string& path) { return ::unlink(path.c_str()); }
int FileOps::RemoveDirectory(const std::string& path) { return ::rmdir(path.c_str()); }

FileOps& SystemFileOps() {
  static FileOps ops;
  return ops;
}

int RemoveTree(FileOps& ops, const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return errno == ENOENT ? 0 : errno;
  if (!S_ISDIR(st.st_mode)) return ops.Unlink(path) == 0 || errno == ENOENT ? 0 : errno;
  std::vector<std::string> names;
  if (DIR* dir = ::opendir(path.c_str())) {
    while (const dirent* e = ::readdir(dir)) {
      const std::string name = e->d_name;
      if (name != "." && name != "..") names.push_back(name);
    }
    ::closedir(dir);
  } else {
    return errno;
  }
  int first = 0;
  for (const std::string& name : names) {
    const int err = RemoveTree(ops, path + "/" + name);
    if (err != 0 && first == 0) first = err;
  }
  if (first != 0) return first;
  return ops.RemoveDirectory(path) == 0 || errno == ENOENT ? 0 : errno;
}

}  // namespace sindyrl
