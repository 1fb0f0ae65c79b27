#include "store/file_journal.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "spdlog/spdlog.h"
#include "store/model_codec.hpp"
#include "store/store_format.hpp"

namespace sindyrl::store {

namespace fs = std::filesystem;

FileJournal::FileJournal(std::string dir, std::string id, const SessionConfig& config,
                         JournalOptions options, std::shared_ptr<LogFlusher> flusher,
                         uint64_t generation, std::shared_ptr<RecordLog> log,
                         uint64_t snapshot_bytes)
    : dir_(std::move(dir)),
      id_(std::move(id)),
      nx_(config.state_dim()),
      nu_(config.action_dim()),
      options_(options),
      flusher_(std::move(flusher)),
      full_buffer_bytes_(static_cast<uint64_t>(config.buffer_capacity) *
                         static_cast<uint64_t>(ReplayBuffer::Stride(nx_, nu_)) * sizeof(double)),
      generation_(generation),
      log_(std::move(log)) {
  Rearm(snapshot_bytes);
}

void FileJournal::Transitions(std::span<const Transition> batch) {
  Append(kTransitions, EncodeTransitions(batch, nx_, nu_));
}

void FileJournal::Model(const ModelSnapshot& snapshot) { Append(kModel, EncodeModel(snapshot)); }

bool FileJournal::WantsSnapshot() const {
  std::lock_guard lock(mu_);
  return !closed_ && options_.snapshot_min_bytes > 0 && log_->bytes() >= next_snapshot_at_;
}

void FileJournal::Snapshot(const ReplayBuffer& buffer,
                           const std::vector<SnapshotPtr>& history) noexcept {
  std::lock_guard lock(mu_);
  if (closed_) return;
  const auto start = std::chrono::steady_clock::now();
  const uint64_t next = generation_ + 1;
  const std::string snap = dir_ + "/" + SnapshotName(next);
  const std::string log = dir_ + "/" + LogName(next);
  const bool sync = options_.fsync != FsyncPolicy::kNever;
  try {
    std::string data(kSnapshotMagic);
    ByteWriter head;
    head.Put<uint64_t>(next);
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
    ByteWriter end;
    end.Put<uint64_t>(records);
    AppendRecord(&data, kSnapshotEnd, end.str());
    WriteFileAtomically(snap, data, sync);
    // From the rename on, the snapshot is the state up to here and the new log what follows.
    std::shared_ptr<RecordLog> fresh = RecordLog::Create(log, kLogMagic, sync);
    if (sync) SyncDirectory(dir_);
    const std::string old_log = log_->path();
    log_ = std::move(fresh);
    std::error_code ec;
    fs::remove(old_log, ec);
    fs::remove(dir_ + "/" + SnapshotName(generation_), ec);
    generation_ = next;
    Rearm(data.size());
    spdlog::debug("session {}: snapshot {} ({} bytes, {} transitions) in {:.3f} s", id_, next,
                  data.size(), buffer.size(),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  } catch (const std::exception& e) {
    // The log still holds everything; try again once it has grown by as much again.
    std::error_code ec;
    fs::remove(snap, ec);
    fs::remove(log, ec);
    next_snapshot_at_ = log_->bytes() + std::max<uint64_t>(options_.snapshot_min_bytes, 1 << 20);
    spdlog::warn("session {}: snapshot failed, the log goes on: {}", id_, e.what());
  }
}

void FileJournal::Rearm(uint64_t snapshot_bytes) {
  next_snapshot_at_ = std::max({options_.snapshot_min_bytes, snapshot_bytes, full_buffer_bytes_});
}

void FileJournal::Close() {
  std::lock_guard lock(mu_);
  closed_ = true;
}

void FileJournal::Append(uint8_t type, const std::string& payload) {
  std::lock_guard lock(mu_);
  if (closed_) throw Error(ErrorCode::kNotFound, "session '" + id_ + "' was deleted");
  try {
    log_->Append(type, payload, options_.fsync == FsyncPolicy::kAlways);
  } catch (const Error& e) {
    spdlog::error("session {}: {}", id_, e.what());
    throw;
  }
  if (flusher_) flusher_->MarkDirty(log_);
}

}  // namespace sindyrl::store
