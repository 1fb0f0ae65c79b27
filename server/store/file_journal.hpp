#pragma once
// One session's journal in its directory (store_format.hpp): every change appended to the
// current log before it reaches memory (Session calls it so), and now and then the whole state
// written as a snapshot that replaces the log.
//
// A failed write fails its request with Error(kStorageUnavailable) and leaves the files as they
// were (the log cuts the partial record off). When the files can no longer be trusted to hold
// exactly what was acknowledged (a failed sync, a cut that failed, a snapshot renamed into place
// whose directory sync failed), the journal refuses every change until it has rewritten the
// whole state from memory (which holds exactly what was acknowledged) as a new snapshot: it
// asks Session for that through WantsSnapshot(), before the next change. So a session heals by
// itself once the disk takes writes again, without a restart, losing and duplicating nothing.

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
  // snapshot (0 when none). flusher: --fsync batch only. `ops` outlives the journal.
  FileJournal(std::string dir, std::string id, const SessionConfig& config, JournalOptions options,
              std::shared_ptr<LogFlusher> flusher, uint64_t generation,
              std::shared_ptr<RecordLog> log, uint64_t snapshot_bytes,
              FileOps& ops = SystemFileOps());

  // Error(kStorageUnavailable) when the record cannot be stored (nothing of it is), or while
  // the files wait to be rewritten; Error(kNotFound) once the session was deleted.
  void Transitions(std::span<const Transition> batch) override;
  void Model(const ModelSnapshot& snapshot) override;
  // From any thread. Remembered even when refused, so the next snapshot holds the policy
  // memory serves; a kPolicy record appended after it.
  void Policy(const PolicySnapshot& policy) override;
  // Also true while the files must be rewritten before the next change.
  bool WantsSnapshot() const override;
  void Snapshot(const ReplayBuffer& buffer,
                const std::vector<SnapshotPtr>& history) noexcept override;

  // The policy a restored session serves, as its record was read (before the journal is
  // shared): written into every snapshot until a newer one comes.
  void SetStoredPolicy(std::string payload);

  // Waits for a write in progress; every later one is refused (404) until Reopen.
  void Close();
  // The session's directory is `dir` again and takes writes (a DELETE that failed).
  void Reopen();
  // Whether the next change must first rewrite the whole state (for tests and the log).
  bool needs_rewrite() const;

 private:
  void Append(uint8_t type, const std::string& payload);
  void AppendLocked(uint8_t type, const std::string& payload);  // requires mu_
  bool NeedsRewriteLocked() const;
  // Compact once the log outgrows the floor, the last snapshot and a full buffer's rows: a
  // session that never fills its buffer is never rewritten, and start-up reads at most about
  // twice a full session's state.
  void Rearm(uint64_t snapshot_bytes);

  const std::string dir_, id_;
  const int nx_, nu_;
  const JournalOptions options_;
  const std::shared_ptr<LogFlusher> flusher_;
  const uint64_t full_buffer_bytes_;
  FileOps& ops_;
  mutable std::mutex mu_;
  bool closed_ = false;
  uint64_t generation_;
  std::shared_ptr<RecordLog> log_;  // null: none since a compaction failed half-way
  // The files may not hold exactly what was acknowledged: rewrite before the next change.
  bool rewrite_ = false;
  int rewrite_err_ = 0;  // the errno of the last failure, for the refusals' message
  uint64_t next_snapshot_at_ = 0;
  std::string policy_;  // the newest policy's record (kPolicy); empty: none
};

}  // namespace sindyrl::store
