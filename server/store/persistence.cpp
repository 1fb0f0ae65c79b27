#include "store/persistence.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "codec/config_json.hpp"
#include "core/error.hpp"
#include "spdlog/spdlog.h"

namespace sindyrl {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kFormatLine = "sindyrl-data 1";
constexpr int kConfigFormat = 1;
constexpr std::string_view kLogMagic = "SRLLOG01";
constexpr std::string_view kSnapshotMagic = "SRLSNAP1";

// Record types.
constexpr uint8_t kTransitions = 1;
constexpr uint8_t kModel = 2;
constexpr uint8_t kSnapshotHeader = 10;
constexpr uint8_t kSnapshotEnd = 11;

constexpr int64_t kSnapshotChunkRows = 8192;

[[noreturn]] void Fail(const std::string& message) { throw Error(ErrorCode::kInternal, message); }

std::string LogName(uint64_t g) { return "log-" + std::to_string(g) + ".bin"; }
std::string SnapshotName(uint64_t g) { return "snapshot-" + std::to_string(g) + ".bin"; }

// "log-12.bin" → 12 for prefix "log-".
std::optional<uint64_t> Generation(const std::string& name, const std::string& prefix) {
  if (name.size() <= prefix.size() + 4 || name.compare(0, prefix.size(), prefix) != 0 ||
      name.compare(name.size() - 4, 4, ".bin") != 0) {
    return std::nullopt;
  }
  const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - 4);
  if (digits.empty() || digits.size() > 18 ||
      !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return std::nullopt;
  }
  return std::stoull(digits);
}

bool ValidId(const std::string& id) {
  return !id.empty() && id.size() <= 80 && std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-';
  });
}

void RemoveTree(const std::string& path) {
  std::error_code ec;
  fs::remove_all(path, ec);
  if (ec) Fail("cannot remove " + path + ": " + ec.message());
}

// ---- payloads ----

void PutRows(ByteWriter* w, const double* rows, int64_t count, int stride) {
  w->Put<uint32_t>(static_cast<uint32_t>(count));
  w->Put<uint32_t>(static_cast<uint32_t>(stride));
  w->PutDoubles(rows, static_cast<size_t>(count * stride));
}

std::string EncodeTransitions(std::span<const Transition> batch, int nx, int nu) {
  const int stride = ReplayBuffer::Stride(nx, nu);
  std::vector<double> rows;
  rows.reserve(batch.size() * static_cast<size_t>(stride));
  for (const Transition& tr : batch) {
    rows.insert(rows.end(), tr.x.data(), tr.x.data() + nx);
    rows.insert(rows.end(), tr.u.data(), tr.u.data() + nu);
    rows.insert(rows.end(), tr.x_next.data(), tr.x_next.data() + nx);
    rows.push_back(tr.t);
  }
  ByteWriter w;
  PutRows(&w, rows.data(), static_cast<int64_t>(batch.size()), stride);
  return std::move(w.str());
}

// Appends the rows of a transitions record; returns how many.
int64_t DecodeRows(std::string_view payload, int stride, const std::string& where,
                   std::vector<double>* rows) {
  ByteReader r(payload, where);
  const auto count = r.Get<uint32_t>();
  const auto got = r.Get<uint32_t>();
  if (static_cast<int>(got) != stride) {
    Fail(where + ": transitions of " + std::to_string(got) + " values; this session's have " +
         std::to_string(stride));
  }
  const size_t n = static_cast<size_t>(count) * static_cast<size_t>(stride);
  const size_t old = rows->size();
  if (n > r.remaining() / sizeof(double)) Fail(where + ": a transitions record is cut short");
  rows->resize(old + n);
  r.GetDoubles(rows->data() + old, n);
  if (!r.done()) Fail(where + ": a transitions record is longer than its contents");
  return count;
}

void PutMatrix(ByteWriter* w, const Eigen::MatrixXd& m) {
  w->Put<uint32_t>(static_cast<uint32_t>(m.rows()));
  w->Put<uint32_t>(static_cast<uint32_t>(m.cols()));
  w->PutDoubles(m.data(), static_cast<size_t>(m.size()));
}

Eigen::MatrixXd GetMatrix(ByteReader* r) {
  const auto rows = r->Get<uint32_t>();
  const auto cols = r->Get<uint32_t>();
  r->Require(static_cast<uint64_t>(rows) * cols, sizeof(double));
  Eigen::MatrixXd m(rows, cols);
  r->GetDoubles(m.data(), static_cast<size_t>(m.size()));
  return m;
}

void PutVector(ByteWriter* w, const Eigen::VectorXd& v) {
  w->Put<uint32_t>(static_cast<uint32_t>(v.size()));
  w->PutDoubles(v.data(), static_cast<size_t>(v.size()));
}

Eigen::VectorXd GetVector(ByteReader* r) {
  const auto n = r->Get<uint32_t>();
  r->Require(n, sizeof(double));
  Eigen::VectorXd v(n);
  r->GetDoubles(v.data(), n);
  return v;
}

void PutStrings(ByteWriter* w, const std::vector<std::string>& s) {
  w->Put<uint32_t>(static_cast<uint32_t>(s.size()));
  for (const auto& x : s) w->PutString(x);
}

std::vector<std::string> GetStrings(ByteReader* r) {
  const auto n = r->Get<uint32_t>();
  r->Require(n, 4);  // each at least its length field
  std::vector<std::string> out;
  out.reserve(n);
  for (uint32_t i = 0; i < n; ++i) out.push_back(r->GetString());
  return out;
}

// Everything a model report and a prediction need, doubles bit for bit.
std::string EncodeModel(const ModelSnapshot& m) {
  ByteWriter w;
  w.Put<int64_t>(m.version);
  w.Put<int64_t>(m.at_transition);
  w.PutString(m.kind);
  if (m.model) {
    const FitResult& f = m.model->fit();
    PutMatrix(&w, f.coefficients);
    w.Put<int32_t>(f.iterations);
    PutVector(&w, f.rmse);
    w.Put<int32_t>(f.nonzero);
    w.Put<int32_t>(f.samples);
    w.Put<double>(f.seconds);
    PutStrings(&w, m.features);
    PutStrings(&w, m.equations);
  } else if (m.nn) {
    const Mlp& net = m.nn->network();
    w.Put<uint32_t>(static_cast<uint32_t>(net.num_layers()));
    for (const DenseLayer& l : net.layers()) {
      PutMatrix(&w, l.w);
      PutMatrix(&w, l.b);
    }
    const NnFitReport& r = m.nn->report();
    w.Put<uint32_t>(static_cast<uint32_t>(r.layers.size()));
    for (int s : r.layers) w.Put<int32_t>(s);
    w.PutString(r.architecture);
    w.Put<int64_t>(r.parameters);
    w.Put<int64_t>(r.samples);
    w.Put<int32_t>(r.steps);
    w.Put<int64_t>(r.total_steps);
    w.Put<int64_t>(r.fit_index);
    w.Put<double>(r.initial_loss);
    w.Put<double>(r.loss);
    PutVector(&w, r.rmse);
    w.Put<double>(r.seconds);
  } else {
    Fail("a model snapshot without a model");
  }
  return std::move(w.str());
}

SnapshotPtr DecodeModel(std::string_view payload, const Session& session,
                        const std::string& where) {
  const SessionConfig& c = session.config();
  ByteReader r(payload, where);
  auto m = std::make_shared<ModelSnapshot>();
  m->version = r.Get<int64_t>();
  m->at_transition = r.Get<int64_t>();
  m->kind = r.GetString();
  if (m->kind != c.model.kind || c.agent.dqn_agent()) {
    Fail(where + ": a " + m->kind + " model in a session whose model.kind is " + c.model.kind);
  }
  if (c.model.sparse()) {
    FitResult f;
    f.coefficients = GetMatrix(&r);
    if (f.coefficients.rows() != c.state_dim() ||
        f.coefficients.cols() != static_cast<Eigen::Index>(session.library().size())) {
      Fail(where + ": coefficients of the wrong shape for this session's library");
    }
    f.support = f.coefficients.array() != 0.0;
    f.iterations = r.Get<int32_t>();
    f.rmse = GetVector(&r);
    f.nonzero = r.Get<int32_t>();
    f.samples = r.Get<int32_t>();
    f.seconds = r.Get<double>();
    m->features = GetStrings(&r);
    m->equations = GetStrings(&r);
    m->model = std::make_shared<SparseModel>(m->kind, session.library(), c.state_dim(),
                                             c.action_dim(), std::move(f));
  } else {
    const auto layers = r.Get<uint32_t>();
    if (layers < 1 || layers > 64)
      Fail(where + ": a network with " + std::to_string(layers) + " layers");
    Mlp net;
    MlpParameters& p = *net.mutable_layers();
    for (uint32_t l = 0; l < layers; ++l) {
      DenseLayer d;
      d.w = GetMatrix(&r);
      const Eigen::MatrixXd b = GetMatrix(&r);
      if (b.rows() != 1 || b.cols() != d.w.cols() || (l > 0 && d.w.rows() != p.back().w.cols())) {
        Fail(where + ": a network whose layers do not fit together");
      }
      d.b = b;
      p.push_back(std::move(d));
    }
    NnFitReport rep;
    const auto n = r.Get<uint32_t>();
    if (n > 64) Fail(where + ": a network report with " + std::to_string(n) + " layers");
    for (uint32_t i = 0; i < n; ++i) rep.layers.push_back(r.Get<int32_t>());
    rep.architecture = r.GetString();
    rep.parameters = r.Get<int64_t>();
    rep.samples = r.Get<int64_t>();
    rep.steps = r.Get<int32_t>();
    rep.total_steps = r.Get<int64_t>();
    rep.fit_index = r.Get<int64_t>();
    rep.initial_loss = r.Get<double>();
    rep.loss = r.Get<double>();
    rep.rmse = GetVector(&r);
    rep.seconds = r.Get<double>();
    try {
      m->nn =
          std::make_shared<NnModel>(std::move(net), c.state_dim(), c.action_dim(), std::move(rep));
    } catch (const Error& e) {
      Fail(where + ": " + e.what());
    }
  }
  if (!r.done()) Fail(where + ": a model record is longer than its contents");
  return m;
}

// What a session directory's records add up to.
struct Replay {
  SessionRestore state;
  int64_t capacity = 0;
  int history_limit = 0;
  int stride = 0;

  void AddRows(std::string_view payload, const std::string& where) {
    state.total_pushed += DecodeRows(payload, stride, where, &state.rows);
    // Only the last `capacity` rows can be kept: drop the rest now and then, not per record.
    const auto held = static_cast<int64_t>(state.rows.size()) / stride;
    if (held > 2 * capacity + kSnapshotChunkRows) {
      state.rows.erase(state.rows.begin(), state.rows.begin() + static_cast<std::ptrdiff_t>(
                                                                    (held - capacity) * stride));
    }
  }
  // Model records are decoded at the end, only the last history_limit of them: a long log
  // holds thousands that the history has dropped.
  std::vector<std::pair<std::string, std::string>> models;  // (payload, file)
  void AddModel(std::string_view payload, const std::string& where) {
    models.emplace_back(std::string(payload), where);
    if (static_cast<int>(models.size()) > 2 * history_limit + 16) {
      models.erase(models.begin(), models.end() - history_limit);
    }
  }
  void DecodeModels(const Session& session) {
    const size_t keep = std::min(models.size(), static_cast<size_t>(history_limit));
    for (size_t i = models.size() - keep; i < models.size(); ++i) {
      state.history.push_back(DecodeModel(models[i].first, session, models[i].second));
    }
    models.clear();
  }
};

}  // namespace

// ---------------------------------------------------------------------------------------------

class FileJournal final : public SessionJournal {
 public:
  FileJournal(std::string dir, std::string id, int nx, int nu, int64_t capacity,
              const StoreOptions& options, std::shared_ptr<LogFlusher> flusher, uint64_t generation,
              std::shared_ptr<RecordLog> log, uint64_t snapshot_bytes)
      : dir_(std::move(dir)),
        id_(std::move(id)),
        nx_(nx),
        nu_(nu),
        options_(options),
        flusher_(std::move(flusher)),
        generation_(generation),
        log_(std::move(log)),
        full_buffer_bytes_(static_cast<uint64_t>(capacity) *
                           static_cast<uint64_t>(ReplayBuffer::Stride(nx, nu)) * sizeof(double)) {
    Rearm(snapshot_bytes);
  }

  void Transitions(std::span<const Transition> batch) override {
    Append(kTransitions, EncodeTransitions(batch, nx_, nu_));
  }
  void Model(const ModelSnapshot& snapshot) override { Append(kModel, EncodeModel(snapshot)); }

  bool WantsSnapshot() const override {
    std::lock_guard lock(mu_);
    return !closed_ && options_.snapshot_min_bytes > 0 && log_->bytes() >= next_snapshot_at_;
  }

  void Snapshot(const ReplayBuffer& buffer,
                const std::vector<SnapshotPtr>& history) noexcept override {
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
      spdlog::debug(
          "session {}: snapshot {} ({} bytes, {} transitions) in {:.3f} s", id_, next, data.size(),
          buffer.size(),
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

  // Compact once the log outgrows the floor, the last snapshot and a full buffer's rows: a
  // session that never fills its buffer is never rewritten, and start-up reads at most about
  // twice a full session's state.
  void Rearm(uint64_t snapshot_bytes) {
    next_snapshot_at_ = std::max({options_.snapshot_min_bytes, snapshot_bytes, full_buffer_bytes_});
  }

  // Waits for a write in progress; every later one is refused.
  void Close() {
    std::lock_guard lock(mu_);
    closed_ = true;
  }

 private:
  void Append(uint8_t type, const std::string& payload) {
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

  const std::string dir_, id_;
  const int nx_, nu_;
  const StoreOptions options_;
  const std::shared_ptr<LogFlusher> flusher_;
  mutable std::mutex mu_;
  bool closed_ = false;
  uint64_t generation_;
  std::shared_ptr<RecordLog> log_;
  uint64_t full_buffer_bytes_ = 0;
  uint64_t next_snapshot_at_ = 0;
};

// ---------------------------------------------------------------------------------------------

LogFlusher::LogFlusher(int period_ms) : period_ms_(period_ms), thread_([this] { Run(); }) {}

LogFlusher::~LogFlusher() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void LogFlusher::MarkDirty(const std::shared_ptr<RecordLog>& log) {
  std::lock_guard lock(mu_);
  dirty_.emplace(log.get(), log);
}

void LogFlusher::FlushNow() {
  std::map<const RecordLog*, std::shared_ptr<RecordLog>> batch;
  {
    std::lock_guard lock(mu_);
    batch.swap(dirty_);
  }
  for (auto& [p, log] : batch) {
    try {
      log->Sync();
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
    }
  }
}

void LogFlusher::Run() {
  std::unique_lock lock(mu_);
  while (!stop_) {
    cv_.wait_for(lock, std::chrono::milliseconds(period_ms_));
    lock.unlock();
    FlushNow();
    lock.lock();
  }
  lock.unlock();
  FlushNow();
}

// ---------------------------------------------------------------------------------------------

SessionStore::SessionStore(StoreOptions options)
    : options_(std::move(options)), sessions_dir_(options_.dir + "/sessions") {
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
    WriteFileAtomically(format, std::string(kFormatLine) + "\n", true);
  }
  if (options_.fsync == FsyncPolicy::kBatch) {
    flusher_ = std::make_shared<LogFlusher>(std::max(1, options_.batch_ms));
  }
}

SessionStore::~SessionStore() = default;

std::string SessionStore::SessionDir(const std::string& id) const {
  return sessions_dir_ + "/" + id;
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
    RemoveTree(staging);
    std::error_code ec;
    fs::create_directory(staging, ec);
    if (ec) Fail("cannot create " + staging + ": " + ec.message());
    const json config = {{"format", kConfigFormat},
                         {"id", id},
                         {"tenant", tenant},
                         {"created_at", session->created_at()},
                         {"config", SessionConfigToJson(session->config())}};
    WriteFileAtomically(staging + "/config.json", config.dump(1) + "\n", sync);
    RecordLog::Create(staging + "/" + LogName(0), kLogMagic, sync);
    if (sync) SyncDirectory(staging);
    if (fs::exists(dir)) Fail("the session directory " + dir + " exists already");
    fs::rename(staging, dir, ec);
    if (ec) Fail("cannot rename " + staging + " to " + dir + ": " + ec.message());
    renamed = true;
    log = RecordLog::OpenAt(dir + "/" + LogName(0), kFileMagicBytes);
    if (sync) SyncDirectory(sessions_dir_);
  } catch (const std::exception& e) {
    std::error_code ec;
    fs::remove_all(staging, ec);
    if (renamed) fs::remove_all(dir, ec);
    spdlog::error("cannot store the new session {}: {}", id, e.what());
    Fail(std::string("cannot store the new session: ") + e.what());
  }
  auto journal = std::make_shared<FileJournal>(
      dir, id, session->config().state_dim(), session->config().action_dim(),
      session->config().buffer_capacity, options_, flusher_, 0, std::move(log), 0);
  session->set_journal(journal);
  std::lock_guard lock(mu_);
  journals_[id] = std::move(journal);
}

void SessionStore::Remove(const std::string& id) {
  std::shared_ptr<FileJournal> journal;
  {
    std::lock_guard lock(mu_);
    const auto it = journals_.find(id);
    if (it != journals_.end()) {
      journal = std::move(it->second);
      journals_.erase(it);
    }
  }
  if (journal) journal->Close();
  const std::string dir = SessionDir(id);
  const std::string doomed = dir + ".deleted";
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  RemoveTree(doomed);
  fs::rename(dir, doomed, ec);
  if (ec) Fail("cannot remove the session directory " + dir + ": " + ec.message());
  // The rename is the deletion: once it is on disk, a restart does not see the session.
  if (options_.fsync != FsyncPolicy::kNever) SyncDirectory(sessions_dir_);
  fs::remove_all(doomed, ec);
  if (ec) spdlog::warn("session {}: cannot remove {}: {}", id, doomed, ec.message());
}

void SessionStore::LoadOne(const std::string& id, LoadReport* report, std::string* tenant,
                           std::shared_ptr<Session>* out) {
  const std::string dir = SessionDir(id);
  const std::string config_path = dir + "/config.json";
  const json stored = json::parse(ReadWholeFile(config_path), nullptr, false);
  if (!stored.is_object() || stored.value("format", 0) != kConfigFormat || !stored.contains("id") ||
      !stored["id"].is_string() || stored["id"] != id || !stored.contains("tenant") ||
      !stored["tenant"].is_string() || !stored.contains("created_at") ||
      !stored["created_at"].is_number() || !stored.contains("config")) {
    Fail(config_path + " is not a session configuration of format " +
         std::to_string(kConfigFormat) + " for session " + id);
  }
  *tenant = stored["tenant"].get<std::string>();
  std::shared_ptr<Session> session;
  try {
    session = std::make_shared<Session>(id, ParseSessionConfig(stored["config"]),
                                        stored["created_at"].get<double>());
  } catch (const Error& e) {
    Fail(config_path + ": " + e.what());
  }
  const SessionConfig& c = session->config();

  // Which generation is current: the newest snapshot (none: 0). Anything older is what an
  // interrupted compaction left behind.
  uint64_t generation = 0;
  bool has_snapshot = false;
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename());
  for (const std::string& name : names) {
    if (const auto g = Generation(name, "snapshot-")) {
      has_snapshot = true;
      generation = std::max(generation, *g);
    }
  }
  for (const std::string& name : names) {
    const auto gs = Generation(name, "snapshot-");
    const auto gl = Generation(name, "log-");
    const bool tmp = name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0;
    if (gl && *gl > generation) {
      Fail(dir + "/" + name + " is newer than every snapshot: the directory was changed by hand");
    }
    if (tmp || (gs && *gs < generation) || (gl && *gl < generation)) {
      std::error_code ec;
      fs::remove(dir + "/" + name, ec);
    }
  }

  Replay replay;
  replay.capacity = c.buffer_capacity;
  replay.history_limit = c.history_limit;
  replay.stride = ReplayBuffer::Stride(c.state_dim(), c.action_dim());
  uint64_t snapshot_bytes = 0;
  if (has_snapshot) {
    const std::string path = dir + "/" + SnapshotName(generation);
    bool header = false, end = false;
    uint64_t records = 0;
    int64_t rows_expected = 0, pushed = 0;
    const ScanResult scan =
        ScanRecords(path, kSnapshotMagic, [&](uint8_t type, std::string_view p) {
          ++records;
          if (end) Fail(path + ": records after the end record");
          if (!header && type != kSnapshotHeader) Fail(path + ": no header record");
          if (type == kSnapshotHeader) {
            ByteReader r(p, path);
            if (r.Get<uint64_t>() != generation)
              Fail(path + ": the header names another generation");
            pushed = r.Get<int64_t>();
            rows_expected = r.Get<int64_t>();
            if (rows_expected < 0 || rows_expected > c.buffer_capacity) {
              Fail(path + ": the header holds more transitions than the buffer");
            }
            replay.state.rows.reserve(static_cast<size_t>(rows_expected * replay.stride));
            header = true;
          } else if (type == kTransitions) {
            DecodeRows(p, replay.stride, path, &replay.state.rows);
          } else if (type == kModel) {
            replay.AddModel(p, path);
          } else if (type == kSnapshotEnd) {
            ByteReader r(p, path);
            if (r.Get<uint64_t>() != records - 1) {  // the records before this one
              Fail(path + ": the end record counts other records");
            }
            end = true;
          } else {
            Fail(path + ": a record of unknown type " + std::to_string(type));
          }
        });
    // A snapshot was synced before it was renamed into place: damage is not a torn write.
    if (scan.torn() || !end) {
      Fail(path + " is damaged (" + (scan.torn() ? scan.tail_problem : "no end record") +
           " at byte " + std::to_string(scan.valid_bytes) + ")");
    }
    if (static_cast<int64_t>(replay.state.rows.size()) != rows_expected * replay.stride) {
      Fail(path + ": the transitions do not add up to the header's count");
    }
    replay.state.total_pushed = pushed;
    snapshot_bytes = scan.file_bytes;
    report->bytes += scan.file_bytes;
  }

  const std::string log_path = dir + "/" + LogName(generation);
  std::shared_ptr<RecordLog> log;
  if (!fs::exists(log_path)) {
    log = RecordLog::Create(log_path, kLogMagic, options_.fsync != FsyncPolicy::kNever);
  } else {
    // About one double per 8 bytes of log, at most what the trimming below keeps.
    replay.state.rows.reserve(
        replay.state.rows.size() +
        std::min<size_t>(
            fs::file_size(log_path) / sizeof(double),
            static_cast<size_t>((2 * c.buffer_capacity + kSnapshotChunkRows) * replay.stride)));
    const ScanResult scan = ScanRecords(log_path, kLogMagic, [&](uint8_t type, std::string_view p) {
      if (type == kTransitions) {
        replay.AddRows(p, log_path);
      } else if (type == kModel) {
        replay.AddModel(p, log_path);
      } else {
        Fail(log_path + ": a record of unknown type " + std::to_string(type));
      }
    });
    report->bytes += scan.file_bytes;
    if (scan.torn()) {
      ++report->torn_tails;
      spdlog::warn(
          "session {}: dropped a torn last record of {} bytes at byte {} of {} ({}); a write "
          "cut short by a crash, never acknowledged with --fsync always",
          id, scan.file_bytes - scan.valid_bytes, scan.valid_bytes, log_path, scan.tail_problem);
    }
    if (scan.valid_bytes < kFileMagicBytes) {
      fs::remove(log_path);
      log = RecordLog::Create(log_path, kLogMagic, options_.fsync != FsyncPolicy::kNever);
    } else {
      log = RecordLog::OpenAt(log_path, scan.valid_bytes);
    }
  }
  replay.DecodeModels(*session);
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
  auto journal =
      std::make_shared<FileJournal>(dir, id, c.state_dim(), c.action_dim(), c.buffer_capacity,
                                    options_, flusher_, generation, std::move(log), snapshot_bytes);
  session->set_journal(journal);
  {
    std::lock_guard lock(mu_);
    journals_[id] = std::move(journal);
  }
  *out = std::move(session);
}

LoadReport SessionStore::LoadAll(SessionRegistry* registry) {
  const auto start = std::chrono::steady_clock::now();
  LoadReport report;
  std::vector<std::string> ids;
  for (const auto& entry : fs::directory_iterator(sessions_dir_)) {
    const std::string name = entry.path().filename();
    const auto ends = [&](const std::string& suffix) {
      return name.size() > suffix.size() &&
             name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    if (ends(".new") || ends(".deleted")) {
      // A creation that never became visible, or a deletion already decided.
      RemoveTree(entry.path());
      continue;
    }
    if (!entry.is_directory() || !ValidId(name)) {
      Fail(entry.path().string() + " is not a session directory");
    }
    ids.push_back(name);
  }
  struct Loaded {
    double created_at;
    std::string id, tenant;
    std::shared_ptr<Session> session;
  };
  std::vector<Loaded> loaded;
  loaded.reserve(ids.size());
  for (const std::string& id : ids) {
    Loaded l;
    l.id = id;
    LoadOne(id, &report, &l.tenant, &l.session);
    l.created_at = l.session->created_at();
    loaded.push_back(std::move(l));
  }
  std::sort(loaded.begin(), loaded.end(), [](const Loaded& a, const Loaded& b) {
    return a.created_at != b.created_at ? a.created_at < b.created_at : a.id < b.id;
  });
  for (Loaded& l : loaded) {
    if (!registry->Insert(l.session, l.tenant)) Fail("session " + l.id + " is stored twice");
  }
  report.sessions = loaded.size();
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace sindyrl
