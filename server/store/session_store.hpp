#pragma once
// sindyrld --data-dir DIR: every session in files (store_format.hpp), so a restarted daemon
// serves it as it was.
//
// A new session is written as ID.new/ and renamed; a deleted one is renamed to ID.deleted/
// and removed; either leftover is removed at start-up. A snapshot replaces the log once the
// log outgrows --snapshot-bytes, the last snapshot and a full buffer's transitions, which
// bounds start-up by about twice a full session's state (buffer plus model history).
// docs/operations.md says what each --fsync mode risks and what is restored for each kind.

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "registry/session_persistence.hpp"
#include "store/file_journal.hpp"
#include "store/log_flusher.hpp"

namespace sindyrl {

struct StoreOptions {
  std::string dir;
  FsyncPolicy fsync = FsyncPolicy::kAlways;
  int batch_ms = 20;                       // --fsync batch: how often dirty logs are synced
  uint64_t snapshot_min_bytes = 1u << 20;  // a log smaller than this is never compacted; 0: never
  FileOps* file_ops = nullptr;             // null: the system's; tests fail or stop chosen calls
};

struct LoadReport {
  size_t sessions = 0;
  int64_t transitions = 0;  // held in the buffers
  int64_t models = 0;       // in the histories
  uint64_t bytes = 0;       // read from snapshots and logs
  size_t torn_tails = 0;    // logs whose torn last record was dropped
  double seconds = 0.0;
};

// A session read back from the directory, with its tenant.
struct StoredSession {
  std::string tenant;
  std::shared_ptr<Session> session;
};

class SessionStore final : public SessionPersistence {
 public:
  // Creates DIR (and DIR/sessions) when missing. Error(kInternal) when it cannot, or when
  // DIR holds something that is not a sindyrl data directory of this format.
  explicit SessionStore(StoreOptions options);
  ~SessionStore() override;
  SessionStore(const SessionStore&) = delete;
  SessionStore& operator=(const SessionStore&) = delete;

  // Writes a new session's files and attaches its journal: call before it is visible.
  // Error(kStorageUnavailable) when a file cannot be written (nothing is left behind).
  void Create(Session* session, const std::string& tenant) override;
  // Deletes a session's files for good before returning (a journal still held by a request
  // refuses its writes from here on). Error(kStorageUnavailable) when the deletion cannot be
  // made durable: the session is then kept as it was, journal and all.
  void Remove(const std::string& id) override;
  // Reads every stored session back, in creation order, each with its journal attached (a
  // torn last log record is dropped with a warning). Error(kInternal) naming the file when a
  // session cannot be restored: the daemon refuses to start rather than lose it silently.
  std::vector<StoredSession> LoadAll(LoadReport* report);

  const StoreOptions& options() const { return options_; }
  std::string SessionDir(const std::string& id) const;

 private:
  StoredSession LoadOne(const std::string& id, LoadReport* report);
  // policy: the restored session's last policy record, or empty.
  void Attach(Session* session, uint64_t generation, std::shared_ptr<RecordLog> log,
              uint64_t snapshot_bytes, std::string policy = {});

  StoreOptions options_;
  FileOps& ops_;
  std::string sessions_dir_;
  std::shared_ptr<store::LogFlusher> flusher_;  // --fsync batch only
  std::mutex mu_;
  std::map<std::string, std::shared_ptr<store::FileJournal>> journals_;
};

}  // namespace sindyrl
