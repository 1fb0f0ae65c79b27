// store/record_log: framing, checksums, torn tails (dropped) versus corruption in the middle
// (refused); and the session's journal contract: a journal that refuses a change leaves the
// session unchanged, and a session restored from what its journal saw is the same session.

#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>

#include "../support/faulty_file_ops.hpp"
#include "learner/dqn_learner.hpp"
#include "learner/sparse_learner.hpp"
#include "session/session.hpp"
#include "store/record_log.hpp"

namespace sindyrl {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  std::string path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "sindyrl-log-XXXXXX").string();
    REQUIRE(mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

struct Seen {
  std::vector<std::pair<uint8_t, std::string>> records;
  ScanResult scan;
};

Seen Scan(const std::string& path) {
  Seen s;
  s.scan = ScanRecords(path, "TESTLOG1", [&](uint8_t type, std::string_view payload) {
    s.records.emplace_back(type, std::string(payload));
  });
  return s;
}

std::string Payload(int i) {
  return std::string(static_cast<size_t>(20 + i * 7), static_cast<char>('a' + i));
}

// A log of five records; returns the offset where each record starts and the end.
std::vector<uint64_t> WriteFive(const std::string& path) {
  auto log = RecordLog::Create(path, "TESTLOG1", false);
  std::vector<uint64_t> offsets;
  for (int i = 0; i < 5; ++i) {
    offsets.push_back(log->bytes());
    log->Append(static_cast<uint8_t>(i + 1), Payload(i), i % 2 == 0);
  }
  offsets.push_back(log->bytes());
  return offsets;
}

void FlipByte(const std::string& path, uint64_t offset) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(offset));
  char c = 0;
  f.read(&c, 1);
  c = static_cast<char>(c ^ 0x5a);
  f.seekp(static_cast<std::streamoff>(offset));
  f.write(&c, 1);
}

TEST_CASE("crc32c matches the standard check value", "[store]") {
  CHECK(Crc32c("123456789", 9) == 0xe3069283u);
  CHECK(Crc32c("", 0) == 0u);
  // Continuing a value is the same as one pass.
  CHECK(Crc32c("56789", 5, Crc32c("1234", 4)) == 0xe3069283u);
  // The instruction path (where the CPU has one) and the table agree at every length.
  CHECK(Crc32cPortable("123456789", 9) == 0xe3069283u);
  Rng rng(3);
  std::string bytes(300, '\0');
  for (char& c : bytes) c = static_cast<char>(rng.NextU64());
  for (size_t n = 0; n <= bytes.size(); n += 7) {
    CAPTURE(n);
    CHECK(Crc32c(bytes.data() + 1, n - (n > 0), 0x1234u) ==
          Crc32cPortable(bytes.data() + 1, n - (n > 0), 0x1234u));
  }
}

TEST_CASE("a record log reads back what was appended", "[store]") {
  TempDir dir;
  const std::string path = dir.path + "/a.log";
  const auto offsets = WriteFive(path);
  const Seen s = Scan(path);
  REQUIRE(s.records.size() == 5);
  for (int i = 0; i < 5; ++i) {
    CHECK(s.records[static_cast<size_t>(i)].first == i + 1);
    CHECK(s.records[static_cast<size_t>(i)].second == Payload(i));
  }
  CHECK_FALSE(s.scan.torn());
  CHECK(s.scan.valid_bytes == offsets.back());
  CHECK(fs::file_size(path) == offsets.back());
}

TEST_CASE("a torn last record is dropped and the log appends after the good ones", "[store]") {
  TempDir dir;
  const std::string path = dir.path + "/a.log";
  const auto offsets = WriteFive(path);
  const uint64_t last = offsets[4];
  const bool truncate = GENERATE(true, false);
  // Cut inside the header, inside the payload, and one byte short; or damage a byte of the
  // header or of the payload.
  const uint64_t at = GENERATE_COPY(last + 3, last + 11, last + 20, offsets[5] - 1);
  CAPTURE(truncate, at);
  if (truncate) {
    fs::resize_file(path, at);
  } else {
    FlipByte(path, at);
  }
  const Seen s = Scan(path);
  CHECK(s.records.size() == 4);
  CHECK(s.scan.torn());
  CHECK(s.scan.valid_bytes == last);
  CHECK_FALSE(s.scan.tail_problem.empty());

  auto log = RecordLog::OpenAt(path, s.scan.valid_bytes);
  CHECK(fs::file_size(path) == last);
  log->Append(9, "after", true);
  log.reset();
  const Seen again = Scan(path);
  REQUIRE(again.records.size() == 5);
  CHECK(again.records.back() == std::make_pair(uint8_t{9}, std::string("after")));
  CHECK_FALSE(again.scan.torn());
}

TEST_CASE("zeros after the last record are a torn tail", "[store]") {
  TempDir dir;
  const std::string path = dir.path + "/a.log";
  const auto offsets = WriteFive(path);
  {
    std::ofstream f(path, std::ios::app | std::ios::binary);
    const std::string zeros(4096, '\0');
    f.write(zeros.data(), static_cast<std::streamsize>(zeros.size()));
  }
  const Seen s = Scan(path);
  CHECK(s.records.size() == 5);
  CHECK(s.scan.valid_bytes == offsets.back());
  CHECK(s.scan.file_bytes == offsets.back() + 4096);
}

TEST_CASE("a damaged record followed by good ones is refused, naming file and offset", "[store]") {
  TempDir dir;
  const std::string path = dir.path + "/a.log";
  const auto offsets = WriteFive(path);
  const uint64_t at = GENERATE_COPY(offsets[2] + 5, offsets[2] + 20, offsets[1]);
  CAPTURE(at);
  FlipByte(path, at);
  std::string message;
  try {
    Scan(path);
  } catch (const Error& e) {
    message = e.what();
  }
  CHECK(message.find(path) != std::string::npos);
  const uint64_t bad = at == offsets[1] ? offsets[1] : offsets[2];
  CHECK(message.find("truncate -s " + std::to_string(bad)) != std::string::npos);
}

TEST_CASE("a file shorter than its magic is an empty torn log, and a wrong magic is refused",
          "[store]") {
  TempDir dir;
  const std::string path = dir.path + "/a.log";
  WriteFive(path);
  fs::resize_file(path, 5);
  Seen s = Scan(path);
  CHECK(s.records.empty());
  CHECK(s.scan.torn());
  CHECK(s.scan.valid_bytes == 0);
  {
    std::ofstream f(path, std::ios::trunc | std::ios::binary);
    f << "OTHERMAG and more";
  }
  CHECK_THROWS_WITH(Scan(path), Catch::Contains("wrong magic"));
}

TEST_CASE("WriteFileAtomically replaces the whole file", "[store]") {
  TempDir dir;
  const std::string path = dir.path + "/f";
  WriteFileAtomically(path, "first", true);
  WriteFileAtomically(path, "second", false);
  CHECK(ReadWholeFile(path) == "second");
  CHECK_FALSE(fs::exists(path + ".tmp"));
}

// ---- failing writes (tests/support/faulty_file_ops.hpp) ----

using sindyrl_test::FaultOf;
using sindyrl_test::FaultyFileOps;
using sindyrl_test::Op;

uint64_t FileSize(const std::string& path) { return fs::file_size(path); }

TEST_CASE("a failed append is cut off, says what failed, and the log goes on", "[store][faults]") {
  // ENOSPC at once, a short write then ENOSPC, EDQUOT, EIO: each leaves the log as it was.
  const auto [err, short_bytes, words] =
      GENERATE(std::make_tuple(ENOSPC, size_t{0}, "the data directory is full"),
               std::make_tuple(ENOSPC, size_t{17}, "the data directory is full"),
               std::make_tuple(EDQUOT, size_t{0}, "over its disk quota"),
               std::make_tuple(EIO, size_t{5}, "disk failed"));
  CAPTURE(err, short_bytes);
  TempDir dir;
  const std::string path = dir.path + "/log";
  FaultyFileOps ops;
  auto log = RecordLog::Create(path, "TESTLOG1", true, ops);
  log->Append(1, Payload(0), true);
  const uint64_t before = log->bytes();
  ops.Add(FaultOf(Op::kWrite, err, "", 0, 1, short_bytes));
  try {
    log->Append(2, Payload(1), true);
    FAIL("the append succeeded");
  } catch (const IoError& e) {
    CHECK(e.code() == ErrorCode::kStorageUnavailable);
    CHECK(e.err() == err);
    CHECK_THAT(e.what(), Catch::Contains("cannot append to " + path));
    CHECK_THAT(StorageProblem(e.err()), Catch::Contains(words));
  }
  CHECK(log->bytes() == before);
  CHECK(FileSize(path) == before);  // the short write's bytes were cut off
  CHECK_FALSE(log->broken());
  log->Append(3, Payload(2), true);
  const Seen seen = Scan(path);
  CHECK_FALSE(seen.scan.torn());
  REQUIRE(seen.records.size() == 2);
  CHECK(seen.records[1] == std::make_pair(uint8_t{3}, Payload(2)));
}

TEST_CASE("a failed sync or a failed cut leaves the log broken: it takes no more appends",
          "[store][faults]") {
  TempDir dir;
  const std::string path = dir.path + "/log";
  FaultyFileOps ops;
  auto log = RecordLog::Create(path, "TESTLOG1", true, ops);
  log->Append(1, Payload(0), true);
  const uint64_t before = log->bytes();
  SECTION("fdatasync fails: the record is cut off, the log broken") {
    ops.Add(FaultOf(Op::kDataSync, EIO));
    CHECK_THROWS_AS(log->Append(2, Payload(1), true), IoError);
    CHECK(FileSize(path) == before);
  }
  SECTION("the write fails and so does the cut: the partial record stays, the log broken") {
    ops.Add(FaultOf(Op::kWrite, ENOSPC, "", 0, 1, 9));
    ops.Add(FaultOf(Op::kTruncate, EIO));
    CHECK_THROWS_AS(log->Append(2, Payload(1), true), IoError);
    CHECK(FileSize(path) == before + 9);
    CHECK(Scan(path).scan.torn());  // a restart would drop it as a torn tail
  }
  SECTION("a background Sync fails") {
    log->Append(2, Payload(1), false);
    ops.Add(FaultOf(Op::kDataSync, EIO));
    CHECK_THROWS_AS(log->Sync(), IoError);
  }
  CHECK(log->broken());
  try {
    log->Append(3, Payload(2), true);
    FAIL("a broken log took an append");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kStorageUnavailable);
  }
}

TEST_CASE("WriteFileAtomically leaves the old file whole when a step before the rename fails",
          "[store][faults]") {
  TempDir dir;
  const std::string path = dir.path + "/f";
  FaultyFileOps ops;
  WriteFileAtomically(path, "first", true, ops);
  const Op op = GENERATE(Op::kCreate, Op::kWrite, Op::kSync, Op::kRename);
  CAPTURE(sindyrl_test::OpName(op));
  ops.Add(FaultOf(op, op == Op::kWrite ? ENOSPC : EIO));
  CHECK_THROWS_AS(WriteFileAtomically(path, "second, longer", true, ops), IoError);
  CHECK(ReadWholeFile(path) == "first");
  CHECK_FALSE(fs::exists(path + ".tmp"));
  ops.Clear();
  WriteFileAtomically(path, "third", true, ops);
  CHECK(ReadWholeFile(path) == "third");
}

TEST_CASE("a failed directory sync after the rename is reported", "[store][faults]") {
  TempDir dir;
  const std::string path = dir.path + "/f";
  FaultyFileOps ops;
  ops.Add(
      FaultOf(Op::kSync, EIO, dir.path + "", 1));  // the file's fsync passes, the directory's fails
  CHECK_THROWS_AS(WriteFileAtomically(path, "data", true, ops), IoError);
  CHECK(ReadWholeFile(path) == "data");  // renamed: the caller must not assume the old file
}

TEST_CASE("a log whose creation fails leaves no file behind", "[store][faults]") {
  TempDir dir;
  const std::string path = dir.path + "/log";
  FaultyFileOps ops;
  const Op op = GENERATE(Op::kWrite, Op::kDataSync);
  ops.Add(FaultOf(op, ENOSPC));
  CHECK_THROWS_AS(RecordLog::Create(path, "TESTLOG1", true, ops), IoError);
  CHECK_FALSE(fs::exists(path));
}

// ---- the session's journal ----

// Records what it is told; throws when asked to.
class MemoryJournal : public SessionJournal {
 public:
  bool refuse_transitions = false;
  bool refuse_models = false;
  std::vector<Transition> transitions;
  std::vector<SnapshotPtr> models;
  int snapshots = 0;

  void Transitions(std::span<const Transition> batch) override {
    if (refuse_transitions) throw Error(ErrorCode::kInternal, "disk full");
    transitions.insert(transitions.end(), batch.begin(), batch.end());
  }
  void Model(const ModelSnapshot& snapshot) override {
    if (refuse_models) throw Error(ErrorCode::kInternal, "disk full");
    models.push_back(std::make_shared<ModelSnapshot>(snapshot));
  }
  bool wants_snapshot = false;
  std::vector<int64_t> snapshot_sizes;  // the buffer's size at each Snapshot

  bool WantsSnapshot() const override { return wants_snapshot; }
  void Snapshot(const ReplayBuffer& buffer, const std::vector<SnapshotPtr>&) noexcept override {
    ++snapshots;
    snapshot_sizes.push_back(buffer.size());
    wants_snapshot = false;
  }

  SessionRestore State(int nx, int nu) const {
    SessionRestore r;
    for (const Transition& tr : transitions) {
      r.rows.insert(r.rows.end(), tr.x.data(), tr.x.data() + nx);
      r.rows.insert(r.rows.end(), tr.u.data(), tr.u.data() + nu);
      r.rows.insert(r.rows.end(), tr.x_next.data(), tr.x_next.data() + nx);
      r.rows.push_back(tr.t);
    }
    r.total_pushed = static_cast<int64_t>(transitions.size());
    r.history = models;
    return r;
  }
};

DqnStats DqnStatsOf(const Session& s) {
  return dynamic_cast<const DqnLearner&>(s.learner()).stats();
}

SessionConfig SmallConfig(const std::string& model, const std::string& agent) {
  SessionConfig c;
  c.state_names = {"p", "v"};
  c.action_names = {"u"};
  c.dt = 0.05;
  c.u_low = Eigen::VectorXd::Constant(1, -1.0);
  c.u_high = Eigen::VectorXd::Constant(1, 1.0);
  c.model.kind = *ParseModelKind(model);
  c.model.library.polynomial_degree = 2;
  c.model.nn.hidden = {8};
  c.model.nn.first_steps = 30;
  c.model.nn.steps = 10;
  c.agent.kind = *ParseAgentKind(agent);
  c.agent.dqn.hidden = {8};
  c.agent.dqn.batch_size = 8;
  c.buffer_capacity = 150;  // wraps: restore keeps the last 150
  c.refit.every = 40;
  c.refit.window = 100;
  c.refit.min_samples = 30;
  c.planner.horizon = 5;
  c.planner.population = 16;
  c.history_limit = 3;
  CostTerm p;
  p.kind = CostTerm::Kind::kState;
  p.index = 0;
  p.target = 0.0;
  p.weight = 1.0;
  c.cost = Cost({p});
  return c;
}

std::vector<Transition> Batch(int n, int seed) {
  Rng rng(static_cast<uint64_t>(seed));
  std::vector<Transition> out;
  for (int i = 0; i < n; ++i) {
    Transition tr;
    tr.x = Eigen::Vector2d(rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    tr.u = Eigen::VectorXd::Constant(1, rng.Uniform(-1, 1));
    tr.x_next = tr.x + 0.05 * Eigen::Vector2d(tr.x(1), tr.u(0) - 0.3 * tr.x(0));
    out.push_back(tr);
  }
  return out;
}

TEST_CASE("a journal that refuses a batch leaves the session unchanged", "[store][session]") {
  const auto [model, agent] =
      GENERATE(std::make_pair("sindy", "mbrl"), std::make_pair("dqn_model", "dqn"));
  CAPTURE(model, agent);
  Session s("s", SmallConfig(std::string(model) == "dqn_model" ? "sindy" : model, agent), 1.0);
  auto journal = std::make_shared<MemoryJournal>();
  s.set_journal(journal);
  s.AddTransitions(Batch(10, 1), {});
  journal->refuse_transitions = true;
  CHECK_THROWS_WITH(s.AddTransitions(Batch(5, 2), {}), "disk full");
  CHECK(s.buffer_size() == 10);
  CHECK(s.total_pushed() == 10);
  if (std::string(agent) == "dqn") CHECK(DqnStatsOf(s).transitions == 10);
  CHECK(journal->transitions.size() == 10);
}

TEST_CASE("a journal that refuses a model: refit fails, an automatic refit is skipped",
          "[store][session]") {
  Session s("s", SmallConfig("sindy", "mbrl"), 1.0);
  auto journal = std::make_shared<MemoryJournal>();
  s.set_journal(journal);
  journal->refuse_models = true;
  // 40 transitions make an automatic refit due: the push succeeds without a model.
  const PushResult r = s.AddTransitions(Batch(40, 1), {});
  CHECK(r.accepted == 40);
  CHECK_FALSE(r.refit);
  CHECK(s.model_version() == 0);
  CHECK_THROWS_WITH(s.Refit(), "disk full");
  CHECK(s.model_version() == 0);
  journal->refuse_models = false;
  // Still due: the next push refits.
  CHECK(s.AddTransitions(Batch(1, 2), {}).refit);
  CHECK(s.model_version() == 1);
  CHECK(journal->models.size() == 1);
}

TEST_CASE("a journal that must rewrite its files gets the state before the next change",
          "[store][session]") {
  // A journal whose log failed a sync refuses changes until it has rewritten the state: the
  // session must offer it the state as it was acknowledged, before the change, not after.
  Session s("s", SmallConfig("sindy", "mbrl"), 1.0);
  auto journal = std::make_shared<MemoryJournal>();
  s.set_journal(journal);
  s.AddTransitions(Batch(10, 1), {});
  journal->wants_snapshot = true;
  s.AddTransitions(Batch(5, 2), {});
  CHECK(journal->snapshot_sizes == std::vector<int64_t>{10});
  s.AddTransitions(Batch(30, 3), {});
  journal->wants_snapshot = true;
  s.Refit();
  CHECK(journal->snapshot_sizes == std::vector<int64_t>{10, 45});
  CHECK(journal->transitions.size() == 45);
}

TEST_CASE("a session restored from its journal is the same session", "[store][session]") {
  const std::string kind = GENERATE("sindy", "ls", "nn", "dqn");
  CAPTURE(kind);
  const std::string agent = kind == "dqn" ? "dqn" : "mbrl";
  const SessionConfig config = SmallConfig(kind == "dqn" ? "sindy" : kind, agent);
  Session a("s", config, 1.0);
  auto journal = std::make_shared<MemoryJournal>();
  a.set_journal(journal);
  for (int i = 0; i < 7; ++i) a.AddTransitions(Batch(30, i), {});
  if (agent == "mbrl") a.Refit();

  Session b("s", config, 1.0);
  b.Restore(journal->State(2, 1));
  CHECK(b.buffer_size() == a.buffer_size());
  CHECK(b.buffer_size() == 150);
  CHECK(b.total_pushed() == 210);
  const TransitionPage pa = a.ReadTransitions(0, 1000), pb = b.ReadTransitions(0, 1000);
  REQUIRE(pa.transitions.size() == pb.transitions.size());
  for (size_t i = 0; i < pa.transitions.size(); ++i) {
    CHECK(pa.transitions[i].x == pb.transitions[i].x);
    CHECK(pa.transitions[i].t == pb.transitions[i].t);
  }
  const Eigen::Vector2d x(0.3, -0.2);
  if (agent == "dqn") {
    // 60 were evicted from the buffer: the restored agent observed the 150 kept.
    CHECK(DqnStatsOf(b).transitions == 150);
    return;
  }
  CHECK(b.model_version() == a.model_version());
  REQUIRE(b.history().size() == a.history().size());
  const Eigen::MatrixXd u = Eigen::MatrixXd::Constant(4, 1, 0.5);
  const Eigen::MatrixXd ya = a.Predict(x, u, 0.0), yb = b.Predict(x, u, 0.0);
  CHECK(ya == yb);  // bitwise
  // Both go on the same way: the next automatic refit comes after the same number of pushes.
  const PushResult ra = a.AddTransitions(Batch(39, 99), {});
  const PushResult rb = b.AddTransitions(Batch(39, 99), {});
  CHECK(ra.refit == rb.refit);
  CHECK(a.AddTransitions(Batch(1, 100), {}).refit == b.AddTransitions(Batch(1, 100), {}).refit);
  CHECK(a.model_version() == b.model_version());
  if (kind != "nn") {
    // Same window, same fit (to rounding: b's window statistics are a fresh build).
    const Eigen::MatrixXd ca = a.current_model()->sparse()->coefficients();
    const Eigen::MatrixXd cb = b.current_model()->sparse()->coefficients();
    CHECK((ca - cb).cwiseAbs().maxCoeff() < 1e-9);
  } else {
    CHECK(b.current_model()->nn()->report().fit_index ==
          a.current_model()->nn()->report().fit_index);
    CHECK(b.current_model()->nn()->report().total_steps ==
          a.current_model()->nn()->report().total_steps);
  }
}

TEST_CASE("a dqn agent replayed from all its transitions acts as the original",
          "[store][session]") {
  SessionConfig config = SmallConfig("sindy", "dqn");
  config.buffer_capacity = 1000;
  Session a("s", config, 1.0);
  auto journal = std::make_shared<MemoryJournal>();
  a.set_journal(journal);
  for (int i = 0; i < 4; ++i) a.AddTransitions(Batch(25, i), {});
  Session b("s", config, 1.0);
  b.Restore(journal->State(2, 1));
  CHECK(DqnStatsOf(b).gradient_steps == DqnStatsOf(a).gradient_steps);
  CHECK(DqnStatsOf(b).epsilon == DqnStatsOf(a).epsilon);
  ActOptions greedy;
  greedy.greedy = true;
  for (double p : {-0.8, -0.1, 0.4, 0.9}) {
    const Eigen::Vector2d x(p, 0.1);
    CHECK(a.Act(x, 0.0, greedy).u == b.Act(x, 0.0, greedy).u);
  }
}

}  // namespace
}  // namespace sindyrl
