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

// Reading (start-up): a failure there stops the daemon, so it is no request's storage error.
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

IoError::IoError(const std::string& operation, const std::string& path, int err)
    : Error(ErrorCode::kStorageUnavailable, operation + " " + path + ": " + std::strerror(err)),
      err_(err) {}

std::string StorageProblem(int err) {
  const std::string why = std::string(" (") + std::strerror(err) + ")";
  switch (err) {
    case ENOSPC:
      return "the data directory is full" + why;
    case EDQUOT:
      return "the data directory is over its disk quota" + why;
    case EIO:
      return "the data directory's disk failed" + why;
    case EROFS:
      return "the data directory is read-only" + why;
    default:
      return "the data directory cannot be written" + why;
  }
}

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

RecordLog::RecordLog(std::string path, int fd, uint64_t size, FileOps* ops)
    : path_(std::move(path)), fd_(fd), size_(size), ops_(ops) {}

RecordLog::~RecordLog() {
  if (fd_ >= 0) ops_->Close(fd_);
}

namespace {

// Writes all of data at offset; 0 or the errno (a write that makes no progress is ENOSPC).
int WriteAll(FileOps& ops, int fd, std::string_view data, uint64_t offset) {
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n =
        ops.Write(fd, data.data() + done, data.size() - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    if (n == 0) return ENOSPC;
    done += static_cast<size_t>(n);
  }
  return 0;
}

}  // namespace

std::unique_ptr<RecordLog> RecordLog::Create(const std::string& path, std::string_view magic,
                                             bool sync, FileOps& ops) {
  const int fd = ops.Open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw IoError("cannot create", path, errno);
  std::unique_ptr<RecordLog> log(new RecordLog(path, fd, 0, &ops));
  const std::string head(magic.substr(0, kFileMagicBytes));
  int err = WriteAll(ops, fd, head, 0);
  if (err == 0 && sync && ops.DataSync(fd) != 0) err = errno;
  if (err != 0) {
    log.reset();
    ops.Unlink(path);
    throw IoError("cannot write", path, err);
  }
  log->size_ = head.size();
  return log;
}

std::unique_ptr<RecordLog> RecordLog::OpenAt(const std::string& path, uint64_t valid_bytes,
                                             bool sync, FileOps& ops) {
  const int fd = ops.Open(path, O_WRONLY | O_CLOEXEC, 0);
  if (fd < 0) throw IoError("cannot open", path, errno);
  std::unique_ptr<RecordLog> log(new RecordLog(path, fd, valid_bytes, &ops));
  struct stat st {};
  if (fstat(fd, &st) != 0) throw IoError("cannot stat", path, errno);
  if (static_cast<uint64_t>(st.st_size) != valid_bytes) {
    if (ops.Truncate(fd, static_cast<off_t>(valid_bytes)) != 0) {
      throw IoError("cannot truncate", path, errno);
    }
    if (sync) log->Sync();
  }
  return log;
}

void RecordLog::Append(uint8_t type, std::string_view payload, bool sync) {
  if (broken()) {
    throw Error(ErrorCode::kStorageUnavailable,
                path_ + " is not written to since an earlier failure; it is replaced first");
  }
  std::string framed;
  framed.reserve(kRecordHeaderBytes + payload.size());
  AppendRecord(&framed, type, payload);
  int err = WriteAll(*ops_, fd_, framed, size_);
  const bool wrote = err == 0;
  if (wrote && sync && ops_->DataSync(fd_) != 0) err = errno;
  if (err != 0) {
    // Cut the partial record off, so the log stays a sequence of good records.
    if (ops_->Truncate(fd_, static_cast<off_t>(size_)) != 0 || wrote) {
      broken_.store(true, std::memory_order_release);
    }
    throw IoError(wrote ? "cannot sync" : "cannot append to", path_, err);
  }
  size_ += framed.size();
}

void RecordLog::Sync() {
  if (ops_->DataSync(fd_) != 0) {
    const int err = errno;
    broken_.store(true, std::memory_order_release);
    throw IoError("cannot sync", path_, err);
  }
}

void SyncDirectory(const std::string& dir, FileOps& ops) {
  const int fd = ops.Open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC, 0);
  if (fd < 0) throw IoError("cannot open the directory", dir, errno);
  const int rc = ops.Sync(fd);
  const int err = errno;
  ops.Close(fd);
  if (rc != 0) throw IoError("cannot sync the directory", dir, err);
}

void WriteSyncedFile(const std::string& path, std::string_view data, bool sync, FileOps& ops) {
  const int fd = ops.Open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw IoError("cannot create", path, errno);
  int err = WriteAll(ops, fd, data, 0);
  const char* what = "cannot write";
  if (err == 0 && sync && ops.Sync(fd) != 0) {
    err = errno;
    what = "cannot sync";
  }
  if (ops.Close(fd) != 0 && err == 0) err = errno;  // NFS reports write-back errors here
  if (err != 0) {
    ops.Unlink(path);
    throw IoError(what, path, err);
  }
}

void WriteFileAtomically(const std::string& path, std::string_view data, bool sync, FileOps& ops) {
  const std::string tmp = path + ".tmp";
  WriteSyncedFile(tmp, data, sync, ops);
  if (ops.Rename(tmp, path) != 0) {
    const int err = errno;
    ops.Unlink(tmp);
    throw IoError("cannot rename " + tmp + " to", path, err);
  }
  if (sync) {
    const size_t slash = path.find_last_of('/');
    SyncDirectory(slash == std::string::npos ? "." : path.substr(0, slash == 0 ? 1 : slash), ops);
  }
}

}  // namespace sindyrl
