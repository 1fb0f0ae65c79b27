#pragma once
// One session's journal in its directory (store_format.hpp): every change appended to the
// current log before it reaches memory (Session calls it so), and now and then the whole state
// written as a snapshot that replaces the log.

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "session/session.hpp"
#include "store/log_flusher.hpp"
#include "store/record_log.hpp"

namespace sindyrl::store {

struct JournalOptions {
  FsyncPolicy fsync = FsyncPolicy::kAlways;
  uint64_t snapshot_min_bytes = 1u << 20;  // a log smaller than this is never compacted; 0: never
};

class FileJournal final : public SessionJournal {
 public:
  // `log` is generation `generation`'s open log; snapshot_bytes the size of that generation's
  // snapshot (0 when none). flusher: --fsync batch only.
  FileJournal(std::string dir, std::string id, const SessionConfig& config, JournalOptions options,
              std::shared_ptr<LogFlusher> flusher, uint64_t generation,
              std::shared_ptr<RecordLog> log, uint64_t snapshot_bytes);

  void Transitions(std::span<const Transition> batch) override;
  void Model(const ModelSnapshot& snapshot) override;
  bool WantsSnapshot() const override;
  void Snapshot(const ReplayBuffer& buffer,
                const std::vector<SnapshotPtr>& history) noexcept override;

  // Waits for a write in progress; every later one is refused.
  void Close();

 private:
  void Append(uint8_t type, const std::string& payload);
  // Compact once the log outgrows the floor, the last snapshot and a full buffer's rows: a
  // session that never fills its buffer is never rewritten, and start-up reads at most about
  // twice a full session's state.
  void Rearm(uint64_t snapshot_bytes);

  const std::string dir_, id_;
  const int nx_, nu_;
  const JournalOptions options_;
  const std::shared_ptr<LogFlusher> flusher_;
  const uint64_t full_buffer_bytes_;
  mutable std::mutex mu_;
  bool closed_ = false;
  uint64_t generation_;
  std::shared_ptr<RecordLog> log_;
  uint64_t next_snapshot_at_ = 0;
};

}  // namespace sindyrl::store
