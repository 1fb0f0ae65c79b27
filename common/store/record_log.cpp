#include "store/record_log.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>

namespace sindyrl {
namespace {

[[noreturn]] void ThrowIo(const std::string& what, const std::string& path, int err = errno) {
  throw Error(ErrorCode::kInternal, what + " " + path + ": " + std::strerror(err));
}

// Slicing-by-8 tables for the reflected Castagnoli polynomial.
struct CrcTables {
  std::array<std::array<uint32_t, 256>, 8> t{};
  CrcTables() {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0x82f63b78u & (0u - (c & 1u)));
      t[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i) {
      for (size_t s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xff];
    }
  }
};
const CrcTables kCrc;

uint32_t LoadU32(const char* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

uint32_t RecordCrc(uint32_t length, uint8_t type, const char* payload) {
  char head[5];
  std::memcpy(head, &length, 4);
  head[4] = static_cast<char>(type);
  return Crc32c(payload, length, Crc32c(head, 5));
}

// The record at `pos` when it is whole and its checksum holds.
bool GoodRecordAt(std::string_view data, size_t pos, uint32_t* length) {
  if (data.size() - pos < kRecordHeaderBytes) return false;
  const char* h = data.data() + pos;
  if (LoadU32(h) != kRecordMarker) return false;
  const uint32_t len = LoadU32(h + 4);
  if (len > kMaxRecordBytes || len > data.size() - pos - kRecordHeaderBytes) return false;
  if (RecordCrc(len, static_cast<uint8_t>(h[12]), h + kRecordHeaderBytes) != LoadU32(h + 8)) {
    return false;
  }
  *length = len;
  return true;
}

std::string Describe(std::string_view data, size_t pos) {
  const size_t left = data.size() - pos;
  if (left < kRecordHeaderBytes)
    return "a partial record header (" + std::to_string(left) + " bytes)";
  const char* h = data.data() + pos;
  if (LoadU32(h) != kRecordMarker) return "no record marker";
  const uint32_t len = LoadU32(h + 4);
  if (len > data.size() - pos - kRecordHeaderBytes) {
    return "a record of " + std::to_string(len) + " bytes with only " +
           std::to_string(left - kRecordHeaderBytes) + " present";
  }
  return "a record whose checksum does not match";
}

}  // namespace

const char* FsyncPolicyName(FsyncPolicy policy) {
  switch (policy) {
    case FsyncPolicy::kAlways:
      return "always";
    case FsyncPolicy::kBatch:
      return "batch";
    case FsyncPolicy::kNever:
      return "never";
  }
  return "?";
}

std::optional<FsyncPolicy> ParseFsyncPolicy(std::string_view name) {
  if (name == "always") return FsyncPolicy::kAlways;
  if (name == "batch") return FsyncPolicy::kBatch;
  if (name == "never") return FsyncPolicy::kNever;
  return std::nullopt;
}

namespace {

#if defined(__x86_64__)
// SSE 4.2 has a CRC-32C instruction: ~10× the table's speed, which start-up notices.
__attribute__((target("sse4.2"))) uint32_t Crc32cHardware(const unsigned char* p, size_t size,
                                                          uint32_t crc) {
  uint64_t c = ~crc;
  while (size >= 8) {
    uint64_t v;
    std::memcpy(&v, p, 8);
    c = __builtin_ia32_crc32di(c, v);
    p += 8;
    size -= 8;
  }
  auto c32 = static_cast<uint32_t>(c);
  while (size--) c32 = __builtin_ia32_crc32qi(c32, *p++);
  return ~c32;
}
const bool kHardwareCrc = [] {
  __builtin_cpu_init();  // static initialisers may run before the library's own
  return __builtin_cpu_supports("sse4.2") != 0;
}();
#endif

}  // namespace

uint32_t Crc32cPortable(const void* data, size_t size, uint32_t crc) {
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  while (size >= 8) {
    uint32_t lo;
    uint32_t hi;
    std::memcpy(&lo, p, 4);
    std::memcpy(&hi, p + 4, 4);
    lo ^= crc;
    crc = kCrc.t[7][lo & 0xff] ^ kCrc.t[6][(lo >> 8) & 0xff] ^ kCrc.t[5][(lo >> 16) & 0xff] ^
          kCrc.t[4][lo >> 24] ^ kCrc.t[3][hi & 0xff] ^ kCrc.t[2][(hi >> 8) & 0xff] ^
          kCrc.t[1][(hi >> 16) & 0xff] ^ kCrc.t[0][hi >> 24];
    p += 8;
    size -= 8;
  }
  while (size--) crc = (crc >> 8) ^ kCrc.t[0][(crc ^ *p++) & 0xff];
  return ~crc;
}

uint32_t Crc32c(const void* data, size_t size, uint32_t crc) {
#if defined(__x86_64__)
  if (kHardwareCrc) return Crc32cHardware(static_cast<const unsigned char*>(data), size, crc);
#endif
  return Crc32cPortable(data, size, crc);
}

void AppendRecord(std::string* out, uint8_t type, std::string_view payload) {
  if (payload.size() > kMaxRecordBytes) {
    throw Error(ErrorCode::kInternal, "a record of " + std::to_string(payload.size()) +
                                          " bytes is larger than the log allows");
  }
  const auto len = static_cast<uint32_t>(payload.size());
  const uint32_t crc = RecordCrc(len, type, payload.data());
  char head[kRecordHeaderBytes];
  std::memcpy(head, &kRecordMarker, 4);
  std::memcpy(head + 4, &len, 4);
  std::memcpy(head + 8, &crc, 4);
  head[12] = static_cast<char>(type);
  out->append(head, kRecordHeaderBytes);
  out->append(payload);
}

namespace {

// An open read-only descriptor of path and its size; throws Error(kInternal) naming the path.
int OpenForReading(const std::string& path, size_t* size) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) ThrowIo("cannot open", path);
  struct stat st {};
  if (fstat(fd, &st) != 0) {
    const int err = errno;
    close(fd);
    ThrowIo("cannot stat", path, err);
  }
  *size = static_cast<size_t>(st.st_size);
  return fd;
}

}  // namespace

std::string ReadWholeFile(const std::string& path) {
  size_t size = 0;
  const int fd = OpenForReading(path, &size);
  std::string data(size, '\0');
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = read(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      close(fd);
      ThrowIo("cannot read", path, err);
    }
    if (n == 0) break;  // shrank meanwhile
    done += static_cast<size_t>(n);
  }
  data.resize(done);
  close(fd);
  return data;
}

ScanResult ScanRecords(const std::string& path, std::string_view magic,
                       const std::function<void(uint8_t, std::string_view)>& visit) {
  // Mapped rather than read: no copy and no zero-filled buffer to fault in first.
  size_t size = 0;
  const int fd = OpenForReading(path, &size);
  void* map = nullptr;
  if (size > 0) {
    map = mmap(nullptr, size, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
    if (map == MAP_FAILED) {
      const int err = errno;
      close(fd);
      ThrowIo("cannot map", path, err);
    }
  }
  close(fd);
  struct Unmap {
    void* p;
    size_t n;
    ~Unmap() {
      if (p) munmap(p, n);
    }
  } unmap{map, size};
  const std::string_view data(static_cast<const char*>(map), size);
  ScanResult r;
  r.file_bytes = data.size();
  if (data.size() < kFileMagicBytes) {
    r.tail_problem = "a partial file header";
    return r;  // created but cut off before its magic was whole: an empty log
  }
  if (data.substr(0, kFileMagicBytes) != magic.substr(0, kFileMagicBytes)) {
    throw Error(ErrorCode::kInternal,
                path + " is not a sindyrl " + std::string(magic) + " file (wrong magic)");
  }
  size_t pos = kFileMagicBytes;
  while (pos < data.size()) {
    uint32_t len = 0;
    if (!GoodRecordAt(data, pos, &len)) break;
    visit(static_cast<uint8_t>(data[pos + 12]), data.substr(pos + kRecordHeaderBytes, len));
    pos += kRecordHeaderBytes + len;
    ++r.records;
  }
  r.valid_bytes = pos;
  if (pos == data.size()) return r;
  r.tail_problem = Describe(data, pos);
  // A torn write leaves nothing good after it; anything good behind a bad record means the
  // bad one was damaged in place.
  const char marker[4] = {
      static_cast<char>(kRecordMarker & 0xff), static_cast<char>((kRecordMarker >> 8) & 0xff),
      static_cast<char>((kRecordMarker >> 16) & 0xff), static_cast<char>(kRecordMarker >> 24)};
  for (size_t at = data.find(std::string_view(marker, 4), pos + 1); at != std::string_view::npos;
       at = data.find(std::string_view(marker, 4), at + 1)) {
    uint32_t len = 0;
    if (GoodRecordAt(data, at, &len)) {
      throw Error(ErrorCode::kInternal,
                  path + " is corrupt at byte " + std::to_string(pos) + " (" + r.tail_problem +
                      ") and holds good records after it (from byte " + std::to_string(at) +
                      "): not a torn tail, so the daemon will not drop them; to accept the loss of "
                      "everything from byte " +
                      std::to_string(pos) + ", truncate the file there (truncate -s " +
                      std::to_string(pos) + " FILE) and restart");
    }
  }
  return r;
}

RecordLog::RecordLog(std::string path, int fd, uint64_t size)
    : path_(std::move(path)), fd_(fd), size_(size) {}

RecordLog::~RecordLog() {
  if (fd_ >= 0) close(fd_);
}

std::unique_ptr<RecordLog> RecordLog::Create(const std::string& path, std::string_view magic,
                                             bool sync) {
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) ThrowIo("cannot create", path);
  std::unique_ptr<RecordLog> log(new RecordLog(path, fd, 0));
  const std::string head(magic.substr(0, kFileMagicBytes));
  if (::write(fd, head.data(), head.size()) != static_cast<ssize_t>(head.size())) {
    ThrowIo("cannot write", path);
  }
  log->size_ = head.size();
  if (sync) log->Sync();
  return log;
}

std::unique_ptr<RecordLog> RecordLog::OpenAt(const std::string& path, uint64_t valid_bytes) {
  const int fd = open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) ThrowIo("cannot open", path);
  std::unique_ptr<RecordLog> log(new RecordLog(path, fd, valid_bytes));
  struct stat st {};
  if (fstat(fd, &st) != 0) ThrowIo("cannot stat", path);
  if (static_cast<uint64_t>(st.st_size) != valid_bytes) {
    if (ftruncate(fd, static_cast<off_t>(valid_bytes)) != 0) ThrowIo("cannot truncate", path);
    log->Sync();
  }
  if (lseek(fd, 0, SEEK_END) < 0) ThrowIo("cannot seek", path);
  return log;
}

void RecordLog::Append(uint8_t type, std::string_view payload, bool sync) {
  if (broken_) {
    throw Error(ErrorCode::kInternal,
                path_ + " could not be repaired after a failed write; restart the daemon");
  }
  std::string framed;
  framed.reserve(kRecordHeaderBytes + payload.size());
  AppendRecord(&framed, type, payload);
  size_t done = 0;
  int err = 0;
  while (done < framed.size()) {
    const ssize_t n = ::write(fd_, framed.data() + done, framed.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      err = n < 0 ? errno : ENOSPC;
      break;
    }
    done += static_cast<size_t>(n);
  }
  if (done == framed.size() && sync && fdatasync(fd_) != 0) err = errno;
  if (err != 0) {
    // Cut the partial record off, so the log stays a sequence of good records.
    if (ftruncate(fd_, static_cast<off_t>(size_)) != 0 ||
        lseek(fd_, static_cast<off_t>(size_), SEEK_SET) < 0) {
      broken_ = true;
    }
    ThrowIo("cannot append to", path_, err);
  }
  size_ += framed.size();
}

void RecordLog::Sync() {
  if (fdatasync(fd_) != 0) ThrowIo("cannot sync", path_);
}

void SyncDirectory(const std::string& dir) {
  const int fd = open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) ThrowIo("cannot open the directory", dir);
  const int rc = fsync(fd);
  const int err = errno;
  close(fd);
  if (rc != 0) ThrowIo("cannot sync the directory", dir, err);
}

void WriteFileAtomically(const std::string& path, std::string_view data, bool sync) {
  const std::string tmp = path + ".tmp";
  const int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) ThrowIo("cannot create", tmp);
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      close(fd);
      std::remove(tmp.c_str());
      ThrowIo("cannot write", tmp, err);
    }
    done += static_cast<size_t>(n);
  }
  if (sync && fsync(fd) != 0) {
    const int err = errno;
    close(fd);
    std::remove(tmp.c_str());
    ThrowIo("cannot sync", tmp, err);
  }
  close(fd);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    ThrowIo("cannot rename " + tmp + " to", path, err);
  }
  if (sync) {
    const size_t slash = path.find_last_of('/');
    SyncDirectory(slash == std::string::npos ? "." : path.substr(0, slash == 0 ? 1 : slash));
  }
}

}  // namespace sindyrl
