#include "store/session_store.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "codec/session_config_codec.hpp"
#include "core/error.hpp"
#include "spdlog/spdlog.h"
#include "store/model_codec.hpp"
#include "store/policy_codec.hpp"
#include "store/storage_failures.hpp"
#include "store/store_format.hpp"

namespace sindyrl {

using namespace store;  // NOLINT: this file's own layer
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

bool ValidId(const std::string& id) {
  return !id.empty() && id.size() <= 80 && std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-';
  });
}

void RemoveTreeOrFail(FileOps& ops, const std::string& path) {
  if (const int err = RemoveTree(ops, path)) {
    Fail("cannot remove " + path + ": " + std::strerror(err));
  }
}

bool EndsWith(const std::string& name, const std::string& suffix) {
  return name.size() > suffix.size() &&
         name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// ---- loading, step by step ----

struct StoredConfig {
  std::string tenant;
  double created_at = 0.0;
  SessionConfig config;
};

// config.json, read as the daemon wrote it: without the limits a request is held to.
StoredConfig ReadStoredConfig(const std::string& dir, const std::string& id) {
  const std::string path = dir + "/config.json";
  const json stored = json::parse(ReadWholeFile(path), nullptr, false);
  if (!stored.is_object() || stored.value("format", 0) != kConfigFormat || !stored.contains("id") ||
      !stored["id"].is_string() || stored["id"] != id || !stored.contains("tenant") ||
      !stored["tenant"].is_string() || !stored.contains("created_at") ||
      !stored["created_at"].is_number() || !stored.contains("config")) {
    Fail(path + " is not a session configuration of format " + std::to_string(kConfigFormat) +
         " for session " + id);
  }
  try {
    return {stored["tenant"].get<std::string>(), stored["created_at"].get<double>(),
            ParseSessionConfig(stored["config"], ConfigSource::kStored)};
  } catch (const Error& e) {
    Fail(path + ": " + e.what());
  }
}

// The current generation is the newest snapshot's (none: 0, without a snapshot). Anything
// older, and temporary files, are what an interrupted compaction left behind: removed.
struct Generations {
  uint64_t current = 0;
  bool has_snapshot = false;
};

Generations CurrentGeneration(const std::string& dir, FileOps& ops) {
  Generations g;
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename());
  for (const std::string& name : names) {
    if (const auto s = Generation(name, "snapshot-")) {
      g.has_snapshot = true;
      g.current = std::max(g.current, *s);
    }
  }
  for (const std::string& name : names) {
    const auto gs = Generation(name, "snapshot-");
    const auto gl = Generation(name, "log-");
    // A compaction creates log G only after snapshot G is renamed into place, and appends to it
    // only after both are synced; after a power loss that kept the log but not the rename, the
    // log is empty (magic at most) and stands for nothing.
    const bool empty_newer_log =
        gl && *gl > g.current && fs::file_size(dir + "/" + name) <= kFileMagicBytes;
    if (gl && *gl > g.current && !empty_newer_log) {
      Fail(dir + "/" + name + " is newer than every snapshot: the directory was changed by hand");
    }
    if (EndsWith(name, ".tmp") || (gs && *gs < g.current) || (gl && *gl < g.current) ||
        empty_newer_log) {
      ops.Unlink(dir + "/" + name);
    }
  }
  return g;
}

// What a session directory's records add up to.
struct Replay {
  SessionRestore state;
  int64_t capacity = 0;
  int history_limit = 0;
  int stride = 0;
  // Model records are decoded at the end, only the last history_limit of them: a long log
  // holds thousands that the history has dropped.
  std::vector<std::pair<std::string, std::string>> models;  // (payload, file)
  // dyna: the last policy record (each one supersedes the previous), decoded at the end.
  std::string policy, policy_where;

  explicit Replay(const SessionConfig& c)
      : capacity(c.buffer_capacity),
        history_limit(c.history_limit),
        stride(ReplayBuffer::Stride(c.state_dim(), c.action_dim())) {}

  void AddRows(std::string_view payload, const std::string& where) {
    state.total_pushed += DecodeRows(payload, stride, where, &state.rows);
    // Only the last `capacity` rows can be kept: drop the rest now and then, not per record.
    const auto held = static_cast<int64_t>(state.rows.size()) / stride;
    if (held > 2 * capacity + kSnapshotChunkRows) {
      state.rows.erase(state.rows.begin(), state.rows.begin() + static_cast<std::ptrdiff_t>(
                                                                    (held - capacity) * stride));
    }
  }
  void AddModel(std::string_view payload, const std::string& where) {
    models.emplace_back(std::string(payload), where);
    if (static_cast<int>(models.size()) > 2 * history_limit + 16) {
      models.erase(models.begin(), models.end() - history_limit);
    }
  }
  void AddPolicy(std::string_view payload, const std::string& where) {
    policy.assign(payload);
    policy_where = where;
  }
  void DecodePolicy(const SessionConfig& config) {
    if (!policy.empty()) state.policy = store::DecodePolicy(policy, config, policy_where);
  }
  void DecodeModels(const Session& session) {
    const size_t keep = std::min(models.size(), static_cast<size_t>(history_limit));
    for (size_t i = models.size() - keep; i < models.size(); ++i) {
      state.history.push_back(DecodeModel(models[i].first, session, models[i].second));
    }
    models.clear();
  }
};

// The snapshot of `generation` into `replay`; its size in bytes. A snapshot was synced before
// it was renamed into place: any damage is corruption, not a torn write.
uint64_t ReadSnapshot(const std::string& path, uint64_t generation, Replay* replay) {
  bool header = false, end = false;
  uint64_t records = 0;
  int64_t rows_expected = 0, pushed = 0;
  const ScanResult scan = ScanRecords(path, kSnapshotMagic, [&](uint8_t type, std::string_view p) {
    ++records;
    if (end) Fail(path + ": records after the end record");
    if (!header && type != kSnapshotHeader) Fail(path + ": no header record");
    if (type == kSnapshotHeader) {
      ByteReader r(p, path);
      if (r.Get<uint64_t>() != generation) Fail(path + ": the header names another generation");
      pushed = r.Get<int64_t>();
      rows_expected = r.Get<int64_t>();
      if (rows_expected < 0 || rows_expected > replay->capacity) {
        Fail(path + ": the header holds more transitions than the buffer");
      }
      replay->state.rows.reserve(static_cast<size_t>(rows_expected * replay->stride));
      header = true;
    } else if (type == kTransitions) {
      DecodeRows(p, replay->stride, path, &replay->state.rows);
    } else if (type == kModel) {
      replay->AddModel(p, path);
    } else if (type == kPolicy) {
      replay->AddPolicy(p, path);
    } else if (type == kSnapshotEnd) {
      ByteReader r(p, path);
      if (r.Get<uint64_t>() != records - 1) Fail(path + ": the end record counts other records");
      end = true;
    } else {
      Fail(path + ": a record of unknown type " + std::to_string(type));
    }
  });
  if (scan.torn() || !end) {
    Fail(path + " is damaged (" + (scan.torn() ? scan.tail_problem : "no end record") +
         " at byte " + std::to_string(scan.valid_bytes) + ")");
  }
  if (static_cast<int64_t>(replay->state.rows.size()) != rows_expected * replay->stride) {
    Fail(path + ": the transitions do not add up to the header's count");
  }
  replay->state.total_pushed = pushed;
  return scan.file_bytes;
}

// The log after the snapshot into `replay`, opened for appending after its last good record
// (a torn tail is dropped with a warning); created empty when absent.
std::shared_ptr<RecordLog> ReadLog(const std::string& path, const std::string& id, bool sync,
                                   Replay* replay, LoadReport* report, FileOps& ops) {
  if (!fs::exists(path)) return RecordLog::Create(path, kLogMagic, sync, ops);
  // About one double per 8 bytes of log, at most what the trimming keeps.
  replay->state.rows.reserve(
      replay->state.rows.size() +
      std::min<size_t>(
          fs::file_size(path) / sizeof(double),
          static_cast<size_t>((2 * replay->capacity + kSnapshotChunkRows) * replay->stride)));
  const ScanResult scan = ScanRecords(path, kLogMagic, [&](uint8_t type, std::string_view p) {
    if (type == kTransitions) {
      replay->AddRows(p, path);
    } else if (type == kModel) {
      replay->AddModel(p, path);
    } else if (type == kPolicy) {
      replay->AddPolicy(p, path);
    } else {
      Fail(path + ": a record of unknown type " + std::to_string(type));
    }
  });
  report->bytes += scan.file_bytes;
  if (scan.torn()) {
    ++report->torn_tails;
    spdlog::warn(
        "session {}: dropped a torn last record of {} bytes at byte {} of {} ({}); a write "
        "cut short by a crash, never acknowledged with --fsync always",
        id, scan.file_bytes - scan.valid_bytes, scan.valid_bytes, path, scan.tail_problem);
  }
  if (scan.valid_bytes < kFileMagicBytes) {
    if (ops.Unlink(path) != 0) throw IoError("cannot remove", path, errno);
    return RecordLog::Create(path, kLogMagic, sync, ops);
  }
  return RecordLog::OpenAt(path, scan.valid_bytes, sync, ops);
}

}  // namespace

SessionStore::SessionStore(StoreOptions options)
    : options_(std::move(options)),
      ops_(options_.file_ops ? *options_.file_ops : SystemFileOps()),
      sessions_dir_(options_.dir + "/sessions") {
  if (options_.dir.empty()) Fail("the data directory is empty");
  std::error_code ec;
  fs::create_directories(sessions_dir_, ec);
  if (ec) Fail("cannot create the data directory " + sessions_dir_ + ": " + ec.message());
  const std::string format = options_.dir + "/FORMAT";
  if (fs::exists(format)) {
    std::string line = ReadWholeFile(format);
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    if (line != kFormatLine) {
      Fail(format + " says '" + line.substr(0, 40) + "'; this sindyrld reads '" + kFormatLine +
           "' data directories");
    }
  } else {
    WriteFileAtomically(format, std::string(kFormatLine) + "\n", true, ops_);
  }
  if (options_.fsync == FsyncPolicy::kBatch) {
    flusher_ = std::make_shared<LogFlusher>(std::max(1, options_.batch_ms));
  }
}

SessionStore::~SessionStore() = default;

std::string SessionStore::SessionDir(const std::string& id) const {
  return sessions_dir_ + "/" + id;
}

void SessionStore::Attach(Session* session, uint64_t generation, std::shared_ptr<RecordLog> log,
                          uint64_t snapshot_bytes, std::string policy) {
  auto journal =
      std::make_shared<FileJournal>(SessionDir(session->id()), session->id(), session->config(),
                                    JournalOptions{options_.fsync, options_.snapshot_min_bytes},
                                    flusher_, generation, std::move(log), snapshot_bytes, ops_);
  // A restored policy stays in the snapshots that replace the log holding its record.
  if (!policy.empty()) journal->SetStoredPolicy(std::move(policy));
  session->set_journal(journal);
  std::lock_guard lock(mu_);
  journals_[session->id()] = std::move(journal);
}

void SessionStore::Create(Session* session, const std::string& tenant) {
  const std::string& id = session->id();
  if (!ValidId(id)) Fail("a session id that cannot name a directory: " + id);
  const std::string dir = SessionDir(id);
  const std::string staging = dir + ".new";
  const bool sync = options_.fsync != FsyncPolicy::kNever;
  std::shared_ptr<RecordLog> log;
  bool renamed = false;
  try {
    RemoveTreeOrFail(ops_, staging);
    if (ops_.MakeDirectory(staging, 0755) != 0) throw IoError("cannot create", staging, errno);
    const json config = {{"format", kConfigFormat},
                         {"id", id},
                         {"tenant", tenant},
                         {"created_at", session->created_at()},
                         {"config", SessionConfigToJson(session->config())}};
    WriteFileAtomically(staging + "/config.json", config.dump(1) + "\n", sync, ops_);
    RecordLog::Create(staging + "/" + LogName(0), kLogMagic, sync, ops_);
    if (sync) SyncDirectory(staging, ops_);
    if (fs::exists(dir)) Fail("the session directory " + dir + " exists already");
    if (ops_.Rename(staging, dir) != 0)
      throw IoError("cannot rename " + staging + " to", dir, errno);
    renamed = true;
    log = RecordLog::OpenAt(dir + "/" + LogName(0), kFileMagicBytes, sync, ops_);
    if (sync) SyncDirectory(sessions_dir_, ops_);
  } catch (const std::exception& e) {
    // Undone by a rename where it was renamed (atomic: a restart removes a *.deleted), then
    // removed; what cannot be removed now is removed at start-up.
    if (renamed && ops_.Rename(dir, dir + ".deleted") == 0) RemoveTree(ops_, dir + ".deleted");
    if (renamed) RemoveTree(ops_, dir);
    RemoveTree(ops_, staging);
    spdlog::error("cannot store the new session {}: {}", id, e.what());
    if (const auto* io = dynamic_cast<const IoError*>(&e)) {
      CountStorageFailure(StorageOperation::kCreate);
      throw Error(ErrorCode::kStorageUnavailable,
                  StorageProblem(io->err()) +
                      ": the new session's files could not be written; no session was created");
    }
    Fail(std::string("cannot store the new session: ") + e.what());
  }
  Attach(session, 0, std::move(log), 0);
}

void SessionStore::Remove(const std::string& id) {
  std::shared_ptr<FileJournal> journal;
  {
    std::lock_guard lock(mu_);
    const auto it = journals_.find(id);
    if (it != journals_.end()) journal = it->second;
  }
  // A request still holding the session writes no more from here (or waits for this).
  if (journal) journal->Close();
  const std::string dir = SessionDir(id);
  const std::string doomed = dir + ".deleted";
  const auto refuse = [&](const IoError& e, bool renamed) {
    CountStorageFailure(StorageOperation::kDelete);
    spdlog::error("session {}: cannot delete: {}", id, e.what());
    if (renamed && ops_.Rename(doomed, dir) != 0) {
      // Neither name can be made durable: in this process the session is gone (a restart
      // removes *.deleted), so it goes from memory too; a power loss may bring it back.
      spdlog::error(
          "session {}: cannot undo the deletion either ({}); deleted, but a power loss "
          "may bring the session back",
          id, std::strerror(errno));
      return;
    }
    if (journal) journal->Reopen();
    throw Error(ErrorCode::kStorageUnavailable,
                StorageProblem(e.err()) + ": session " + id +
                    "'s files could not be removed; the session is kept as it was");
  };
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  RemoveTree(ops_,
             doomed);  // a leftover of a deletion that could not finish (else the rename fails)
  if (ops_.Rename(dir, doomed) != 0) {
    refuse(IoError("cannot rename " + dir + " to", doomed, errno), false);
    return;
  }
  // The rename is the deletion: once it is on disk, a restart does not see the session.
  if (options_.fsync != FsyncPolicy::kNever) {
    try {
      SyncDirectory(sessions_dir_, ops_);
    } catch (const IoError& e) {
      refuse(e, true);
      return;
    }
  }
  {
    std::lock_guard lock(mu_);
    journals_.erase(id);
  }
  if (const int err = RemoveTree(ops_, doomed)) {
    spdlog::warn("session {}: cannot remove {}: {} (removed at the next start)", id, doomed,
                 std::strerror(err));
  }
}

StoredSession SessionStore::LoadOne(const std::string& id, LoadReport* report) {
  const std::string dir = SessionDir(id);
  StoredConfig stored = ReadStoredConfig(dir, id);
  std::shared_ptr<Session> session;
  try {
    session = std::make_shared<Session>(id, std::move(stored.config), stored.created_at);
  } catch (const Error& e) {
    Fail(dir + "/config.json: " + e.what());
  }
  const SessionConfig& c = session->config();
  const Generations g = CurrentGeneration(dir, ops_);
  Replay replay(c);
  uint64_t snapshot_bytes = 0;
  if (g.has_snapshot) {
    snapshot_bytes = ReadSnapshot(dir + "/" + SnapshotName(g.current), g.current, &replay);
    report->bytes += snapshot_bytes;
  }
  std::shared_ptr<RecordLog> log =
      ReadLog(dir + "/" + LogName(g.current), id, options_.fsync != FsyncPolicy::kNever, &replay,
              report, ops_);
  replay.DecodeModels(*session);
  replay.DecodePolicy(c);
  // Models are stored in fit order; the newest is current.
  for (size_t i = 1; i < replay.state.history.size(); ++i) {
    if (replay.state.history[i]->version <= replay.state.history[i - 1]->version) {
      Fail(dir + ": model versions out of order");
    }
  }
  report->transitions += std::min<int64_t>(
      static_cast<int64_t>(replay.state.rows.size()) / replay.stride, c.buffer_capacity);
  report->models +=
      std::min<int64_t>(static_cast<int64_t>(replay.state.history.size()), c.history_limit);
  try {
    session->Restore(std::move(replay.state));
  } catch (const Error& e) {
    Fail(dir + ": cannot restore the session: " + e.what());
  }
  Attach(session.get(), g.current, std::move(log), snapshot_bytes, std::move(replay.policy));
  return {std::move(stored.tenant), std::move(session)};
}

std::vector<StoredSession> SessionStore::LoadAll(LoadReport* report) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::string> ids;
  for (const auto& entry : fs::directory_iterator(sessions_dir_)) {
    const std::string name = entry.path().filename();
    if (EndsWith(name, ".new") || EndsWith(name, ".deleted")) {
      // A creation that never became visible, or a deletion already decided.
      RemoveTreeOrFail(ops_, entry.path());
      continue;
    }
    if (!entry.is_directory() || !ValidId(name)) {
      Fail(entry.path().string() + " is not a session directory");
    }
    ids.push_back(name);
  }
  std::vector<StoredSession> loaded;
  loaded.reserve(ids.size());
  for (const std::string& id : ids) loaded.push_back(LoadOne(id, report));
  std::sort(loaded.begin(), loaded.end(), [](const StoredSession& a, const StoredSession& b) {
    const double ta = a.session->created_at(), tb = b.session->created_at();
    return ta != tb ? ta < tb : a.session->id() < b.session->id();
  });
  report->sessions = loaded.size();
  report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return loaded;
}

}  // namespace sindyrl
