#include "store/file_journal.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <filesystem>

#include "spdlog/spdlog.h"
#include "store/model_codec.hpp"
#include "store/policy_codec.hpp"
#include "store/storage_failures.hpp"
#include "store/store_format.hpp"

namespace sindyrl::store {

namespace fs = std::filesystem;

namespace {

int ErrnoOf(const std::exception& e) {
  const auto* io = dynamic_cast<const IoError*>(&e);
  return io ? io->err() : 0;
}

// The whole state as a snapshot file of generation `generation`; policy: a kPolicy payload
// after the models, or empty.
std::string EncodeSnapshot(uint64_t generation, const ReplayBuffer& buffer,
                           const std::vector<SnapshotPtr>& history, const std::string& policy) {
  std::string data(kSnapshotMagic);
  ByteWriter head;
  head.Put<uint64_t>(generation);
  head.Put<int64_t>(buffer.total_pushed());
  head.Put<int64_t>(buffer.size());
  head.Put<uint32_t>(static_cast<uint32_t>(buffer.stride()));
  head.Put<uint32_t>(static_cast<uint32_t>(history.size()));
  AppendRecord(&data, kSnapshotHeader, head.str());
  uint64_t records = 1;
  std::vector<double> rows;
  for (int64_t first = 0; first < buffer.size(); first += kSnapshotChunkRows) {
    const int64_t n = std::min(kSnapshotChunkRows, buffer.size() - first);
    rows.clear();
    buffer.CopyRows(first, n, &rows);
    ByteWriter w;
    PutRows(&w, rows.data(), n, buffer.stride());
    AppendRecord(&data, kTransitions, w.str());
    ++records;
  }
  for (const SnapshotPtr& m : history) {
    AppendRecord(&data, kModel, EncodeModel(*m));
    ++records;
  }
  if (!policy.empty()) {
    AppendRecord(&data, kPolicy, policy);
    ++records;
  }
  ByteWriter end;
  end.Put<uint64_t>(records);
  AppendRecord(&data, kSnapshotEnd, end.str());
  return data;
}

}  // namespace

FileJournal::FileJournal(std::string dir, std::string id, const SessionConfig& config,
                         JournalOptions options, std::shared_ptr<LogFlusher> flusher,
                         uint64_t generation, std::shared_ptr<RecordLog> log,
                         uint64_t snapshot_bytes, FileOps& ops)
    : dir_(std::move(dir)),
      id_(std::move(id)),
      nx_(config.state_dim()),
      nu_(config.action_dim()),
      options_(options),
      flusher_(std::move(flusher)),
      full_buffer_bytes_(static_cast<uint64_t>(config.buffer_capacity) *
                         static_cast<uint64_t>(ReplayBuffer::Stride(nx_, nu_)) * sizeof(double)),
      ops_(ops),
      generation_(generation),
      log_(std::move(log)) {
  Rearm(snapshot_bytes);
}

void FileJournal::Transitions(std::span<const Transition> batch) {
  Append(kTransitions, EncodeTransitions(batch, nx_, nu_));
}

void FileJournal::Model(const ModelSnapshot& snapshot) { Append(kModel, EncodeModel(snapshot)); }

void FileJournal::Policy(const PolicySnapshot& policy) {
  std::string payload = EncodePolicy(policy);  // outside the lock: it copies every weight
  std::lock_guard lock(mu_);
  // The learner trains one policy at a time, so they come in version order.
  policy_ = std::move(payload);
  AppendLocked(kPolicy, policy_);
}

void FileJournal::SetStoredPolicy(std::string payload) {
  std::lock_guard lock(mu_);
  policy_ = std::move(payload);
}

bool FileJournal::NeedsRewriteLocked() const { return rewrite_ || !log_ || log_->broken(); }

bool FileJournal::needs_rewrite() const {
  std::lock_guard lock(mu_);
  return NeedsRewriteLocked();
}

bool FileJournal::WantsSnapshot() const {
  std::lock_guard lock(mu_);
  if (closed_) return false;
  return NeedsRewriteLocked() ||
         (options_.snapshot_min_bytes > 0 && log_->bytes() >= next_snapshot_at_);
}

void FileJournal::Snapshot(const ReplayBuffer& buffer,
                           const std::vector<SnapshotPtr>& history) noexcept {
  std::lock_guard lock(mu_);
  if (closed_) return;
  const bool repair = NeedsRewriteLocked();
  const auto start = std::chrono::steady_clock::now();
  const uint64_t next = generation_ + 1;
  const std::string snap = dir_ + "/" + SnapshotName(next);
  const std::string tmp = snap + ".tmp";
  const std::string log = dir_ + "/" + LogName(next);
  const bool sync = options_.fsync != FsyncPolicy::kNever;
  size_t bytes = 0;
  // 1. The whole state, written and synced beside the live files, then renamed into place.
  try {
    const std::string data = EncodeSnapshot(next, buffer, history, policy_);
    bytes = data.size();
    WriteSyncedFile(tmp, data, sync, ops_);
    if (ops_.Rename(tmp, snap) != 0) {
      const int err = errno;
      ops_.Unlink(tmp);
      throw IoError("cannot rename " + tmp + " to", snap, err);
    }
  } catch (const std::exception& e) {
    CountStorageFailure(StorageOperation::kSnapshot);
    if (repair) {
      rewrite_ = true;
      rewrite_err_ = ErrnoOf(e);
      spdlog::warn("session {}: cannot rewrite its files yet, its changes are refused: {}", id_,
                   e.what());
    } else {
      // The log still holds everything; try again once it has grown by the threshold again
      // (not at every change: on a full disk each try would write the whole state).
      next_snapshot_at_ = log_->bytes() + std::max(options_.snapshot_min_bytes, full_buffer_bytes_);
      spdlog::warn("session {}: snapshot failed, the log goes on: {}", id_, e.what());
    }
    return;
  }
  // 2. From the rename on, the snapshot is the state up to here and what follows goes to a
  // new log: roll forward, never back to the old log (a restart would drop it).
  generation_ = next;
  Rearm(bytes);
  log_.reset();
  try {
    ops_.Unlink(log);  // a leftover of an attempt that failed here
    log_ = RecordLog::Create(log, kLogMagic, sync, ops_);
    if (sync) SyncDirectory(dir_, ops_);
  } catch (const std::exception& e) {
    // Whether the rename and the new log are on disk is not known: write it all again before
    // the next change.
    CountStorageFailure(StorageOperation::kSnapshot);
    log_.reset();
    rewrite_ = true;
    rewrite_err_ = ErrnoOf(e);
    spdlog::warn(
        "session {}: snapshot {} is in place but its log is not: {}; the files are "
        "rewritten before the next change",
        id_, next, e.what());
    return;
  }
  rewrite_ = false;
  // 3. Older generations are no longer needed (start-up removes any left behind).
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir_, ec)) {
    const std::string name = entry.path().filename();
    const auto gs = Generation(name, "snapshot-");
    const auto gl = Generation(name, "log-");
    if ((gs && *gs < next) || (gl && *gl < next)) ops_.Unlink(entry.path());
  }
  if (repair) {
    spdlog::info(
        "session {}: files rewritten after a storage failure (generation {}, {} bytes);"
        " changes are accepted again",
        id_, next, bytes);
  }
  spdlog::debug("session {}: snapshot {} ({} bytes, {} transitions) in {:.3f} s", id_, next, bytes,
                buffer.size(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

void FileJournal::Rearm(uint64_t snapshot_bytes) {
  next_snapshot_at_ = std::max({options_.snapshot_min_bytes, snapshot_bytes, full_buffer_bytes_});
}

void FileJournal::Close() {
  std::lock_guard lock(mu_);
  closed_ = true;
}

void FileJournal::Reopen() {
  std::lock_guard lock(mu_);
  closed_ = false;
}

void FileJournal::Append(uint8_t type, const std::string& payload) {
  std::lock_guard lock(mu_);
  AppendLocked(type, payload);
}

void FileJournal::AppendLocked(uint8_t type, const std::string& payload) {
  if (closed_) throw Error(ErrorCode::kNotFound, "session '" + id_ + "' was deleted");
  if (NeedsRewriteLocked()) {
    throw Error(ErrorCode::kStorageUnavailable,
                (rewrite_err_ ? StorageProblem(rewrite_err_) : std::string("a write failed")) +
                    ": session " + id_ +
                    " takes no change until its files are rewritten after an earlier failure, "
                    "which is tried at each request; nothing of this request was stored");
  }
  try {
    log_->Append(type, payload, options_.fsync == FsyncPolicy::kAlways);
  } catch (const IoError& e) {
    CountStorageFailure(StorageOperation::kAppend);
    rewrite_err_ = e.err();
    spdlog::error("session {}: {}{}", id_, e.what(),
                  log_->broken() ? "; its files are rewritten before its next change" : "");
    throw Error(ErrorCode::kStorageUnavailable,
                StorageProblem(e.err()) + ": session " + id_ +
                    "'s log could not be written; nothing of this request was stored");
  }
  if (flusher_) flusher_->MarkDirty(log_);
}

}  // namespace sindyrl::store
