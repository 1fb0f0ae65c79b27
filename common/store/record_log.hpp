#pragma once
// An append-only file of checksummed records, and the small binary codec its users write
// payloads with. No knowledge of sessions here (server/store/ maps sessions onto files).
//
// File: an 8-byte magic naming its kind, then records, each
//   [u32 marker][u32 length][u32 crc32c][u8 type][length bytes of payload]
// little-endian, the CRC-32C covering length, type and payload. The marker is what a scan
// searches for after a bad record: a bad record with no good one after it is a torn tail
// (a write cut short by a crash: dropped); a bad record followed by a good one is corruption
// in the middle of the log, which a scan refuses (throws) rather than silently losing the
// records behind it.

#include <atomic>
#include <bit>
#include <cstdint>
#include <cstring>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "core/error.hpp"
#include "store/file_ops.hpp"

namespace sindyrl {

static_assert(std::endian::native == std::endian::little, "the record format is little-endian");

// When an appended record reaches the disk (see docs: operations, persistence).
enum class FsyncPolicy {
  kAlways,  // fdatasync before Append returns
  kBatch,   // a background flusher syncs dirty logs every few milliseconds
  kNever,   // the kernel writes back when it likes
};
const char* FsyncPolicyName(FsyncPolicy policy);  // "always", "batch", "never"
std::optional<FsyncPolicy> ParseFsyncPolicy(std::string_view name);

// CRC-32C (Castagnoli), as iSCSI and ext4 use; `crc` continues an earlier value.
uint32_t Crc32c(const void* data, size_t size, uint32_t crc = 0);
uint32_t Crc32cPortable(const void* data, size_t size, uint32_t crc = 0);  // the table version

inline constexpr uint32_t kRecordMarker = 0x7ec0d5a1u;
inline constexpr size_t kRecordHeaderBytes = 13;
inline constexpr uint32_t kMaxRecordBytes = 1u << 30;
inline constexpr size_t kFileMagicBytes = 8;

// A file operation that failed while durable state was being written: Error(kStorageUnavailable)
// whose message names the operation and the file ("cannot append to DIR/log-0.bin: No space
// left on device"), for the log; callers tell clients StorageProblem(err()) without the path.
class IoError : public Error {
 public:
  IoError(const std::string& operation, const std::string& path, int err);
  int err() const { return err_; }

 private:
  int err_;
};

// What a failed write's errno means for the data directory, as the start of a sentence: "the
// data directory is full (No space left on device)", "... is over its disk quota ...", "the
// data directory's disk failed (Input/output error)", "... is read-only ...", else "the
// data directory cannot be written (...)".
std::string StorageProblem(int err);

// Appends one framed record to `out`.
void AppendRecord(std::string* out, uint8_t type, std::string_view payload);

struct ScanResult {
  uint64_t file_bytes = 0;
  uint64_t valid_bytes = 0;  // end of the last good record: a torn tail starts here
  uint64_t records = 0;
  std::string tail_problem;  // why the tail was dropped ("" when it was not)
  bool torn() const { return valid_bytes < file_bytes; }
};

// Calls visit(type, payload) for each good record in order. A file shorter than its magic is
// an empty log with a torn tail. Throws Error(kInternal) naming the file when it cannot be
// read, its magic is not `magic`, or a bad record is followed by a good one (with the offset,
// so an operator who accepts the loss can truncate there). A throwing visitor stops the scan.
ScanResult ScanRecords(const std::string& path, std::string_view magic,
                       const std::function<void(uint8_t type, std::string_view payload)>& visit);

// One open log, appended by one writer at a time (the caller serialises); Sync may run
// concurrently from a flusher thread. Every change goes through `ops`.
class RecordLog {
 public:
  // Creates `path` (which must not exist) holding only the magic; synced when `sync`. Throws
  // IoError (and removes what it created).
  static std::unique_ptr<RecordLog> Create(const std::string& path, std::string_view magic,
                                           bool sync, FileOps& ops = SystemFileOps());
  // Opens an existing log for appending after its first `valid_bytes` (a torn tail beyond
  // them is cut off, and the cut synced unless `sync` is false: --fsync never).
  static std::unique_ptr<RecordLog> OpenAt(const std::string& path, uint64_t valid_bytes,
                                           bool sync = true, FileOps& ops = SystemFileOps());
  ~RecordLog();
  RecordLog(const RecordLog&) = delete;
  RecordLog& operator=(const RecordLog&) = delete;

  // Writes the whole record (then fdatasync when `sync`). On failure the file is cut back to
  // where it was and IoError thrown. The log is then broken() when the cut failed too, or
  // when what failed was the sync.
  void Append(uint8_t type, std::string_view payload, bool sync);
  // fdatasync; throws IoError, and the log is broken() from then on.
  void Sync();
  // A broken log refuses every Append: its file may hold what was never acknowledged (a cut
  // that failed), or may miss what was (after a failed fsync the kernel may drop the pages
  // it could not write and not say so again, so a second fsync proves nothing). Its owner
  // replaces it with a file written afresh from what it knows.
  bool broken() const { return broken_.load(std::memory_order_acquire); }
  uint64_t bytes() const { return size_; }
  const std::string& path() const { return path_; }

 private:
  RecordLog(std::string path, int fd, uint64_t size, FileOps* ops);
  std::string path_;
  int fd_ = -1;
  uint64_t size_ = 0;
  FileOps* ops_;
  std::atomic<bool> broken_{false};
};

// Writes `data` to path + ".tmp", syncs it, renames it over `path` and syncs the directory
// (sync false: no fsyncs, the rename still makes it all-or-nothing for a process crash).
// Throws IoError; a failure before the rename leaves `path` as it was and no .tmp behind.
void WriteFileAtomically(const std::string& path, std::string_view data, bool sync,
                         FileOps& ops = SystemFileOps());
// The two halves of it, for callers that must know which one failed: WriteSyncedFile writes
// and (when `sync`) fsyncs `path` whole, removing it on failure.
void WriteSyncedFile(const std::string& path, std::string_view data, bool sync,
                     FileOps& ops = SystemFileOps());
void SyncDirectory(const std::string& dir, FileOps& ops = SystemFileOps());  // throws IoError
std::string ReadWholeFile(const std::string& path);  // throws Error(kInternal)

// ---- payload codec: fixed-width little-endian fields ----

class ByteWriter {
 public:
  template <typename T>
  void Put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out_.append(b, sizeof(T));
  }
  void PutDoubles(const double* p, size_t n) {
    out_.append(reinterpret_cast<const char*>(p), n * sizeof(double));
  }
  void PutString(std::string_view s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size()));
    out_.append(s);
  }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

// Reads what ByteWriter wrote; every overrun throws Error(kInternal) with `what` in it.
class ByteReader {
 public:
  ByteReader(std::string_view in, std::string what) : in_(in), what_(std::move(what)) {}
  template <typename T>
  T Get() {
    T v;
    std::memcpy(&v, Take(sizeof(T)), sizeof(T));
    return v;
  }
  void GetDoubles(double* p, size_t n) {
    if (n > remaining() / sizeof(double)) Overrun();
    std::memcpy(p, Take(n * sizeof(double)), n * sizeof(double));
  }
  std::string GetString() {
    const auto n = Get<uint32_t>();
    const char* p = Take(n);
    return std::string(p, n);
  }
  // Throws unless `count` items of `size` bytes each are left.
  void Require(uint64_t count, size_t size) const {
    if (count > remaining() / size) Overrun();
  }
  size_t remaining() const { return in_.size() - pos_; }
  bool done() const { return pos_ == in_.size(); }

 private:
  const char* Take(size_t n) {
    if (n > in_.size() - pos_) Overrun();
    const char* p = in_.data() + pos_;
    pos_ += n;
    return p;
  }
  [[noreturn]] void Overrun() const {
    throw Error(ErrorCode::kInternal, what_ + ": a record is shorter than its contents");
  }
  std::string_view in_;
  size_t pos_ = 0;
  std::string what_;
};

}  // namespace sindyrl
