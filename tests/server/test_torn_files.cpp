// The cheap half of the crash points (the other: tests/integration/test_crash_points.cpp): a
// crash cuts the file being written at any byte. A log cut at every byte of its last request's
// records, and a snapshot cut at every byte while it was being written (or whole, renamed into
// place, before or after its new log), restore a state that was acknowledged, never a partial
// record. "Restart" is SessionStore::LoadAll on a copy of the directory.

#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <map>

#include "../support/faulty_file_ops.hpp"
#include "store/session_store.hpp"

namespace sindyrl {
namespace {

namespace fs = std::filesystem;
using sindyrl_test::FaultOf;
using sindyrl_test::FaultyFileOps;
using sindyrl_test::Op;

struct TempDir {
  std::string path;
  TempDir() {
    // In memory where there is a tmpfs: these tests are about what the store writes, not
    // about the disk (tests/integration/test_disk_full.cpp is), and copy it a thousand times.
    const fs::path base = fs::is_directory("/dev/shm") ? "/dev/shm" : fs::temp_directory_path();
    std::string tmpl = (base / "sindyrl-torn-XXXXXX").string();
    REQUIRE(mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

SessionConfig Config() {
  SessionConfig c;
  c.state_names = {"p", "v"};
  c.action_names = {"u"};
  c.dt = 0.05;
  c.u_low = Eigen::VectorXd::Constant(1, -1.0);
  c.u_high = Eigen::VectorXd::Constant(1, 1.0);
  c.model.kind = *ParseModelKind("sindy");
  c.model.library.polynomial_degree = 2;
  c.buffer_capacity = 40;
  c.refit.every = 10;
  c.refit.window = 40;
  c.refit.min_samples = 10;
  c.history_limit = 3;
  CostTerm p;
  p.kind = CostTerm::Kind::kState;
  p.index = 0;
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

struct View {
  std::vector<double> rows;
  int64_t total_pushed = 0;
  int64_t version = 0;
  std::vector<double> coefficients;
  bool operator==(const View&) const = default;
};

View ViewOf(const Session& s) {
  View v;
  for (const Transition& tr : s.ReadTransitions(0, 1 << 20).transitions) {
    for (const Eigen::VectorXd* part : {&tr.x, &tr.u, &tr.x_next}) {
      v.rows.insert(v.rows.end(), part->data(), part->data() + part->size());
    }
    v.rows.push_back(tr.t);
  }
  v.total_pushed = s.total_pushed();
  v.version = s.model_version();
  if (const SnapshotPtr m = s.current_model()) {
    const Eigen::MatrixXd& c = m->sparse()->coefficients();
    v.coefficients.assign(c.data(), c.data() + c.size());
  }
  return v;
}

std::ostream& operator<<(std::ostream& os, const View& v) {
  return os << "{" << v.rows.size() / 6 << " rows, pushed " << v.total_pushed << ", version "
            << v.version << "}";
}

struct Restarted {
  std::map<std::string, View> sessions;
  size_t torn_tails = 0;
};

// `prepare` changes a copy of `dir`, which is then loaded as a restarted daemon would.
Restarted Restart(const std::string& dir,
                  const std::function<void(const std::string& copy)>& prepare) {
  TempDir copy;
  fs::copy(dir, copy.path, fs::copy_options::recursive);
  prepare(copy.path + "/sessions/s1");
  StoreOptions o;
  o.dir = copy.path;
  o.fsync = FsyncPolicy::kNever;  // what is loaded does not depend on it; the test's time does
  SessionStore store(o);
  LoadReport report;
  Restarted r;
  for (const StoredSession& s : store.LoadAll(&report))
    r.sessions[s.session->id()] = ViewOf(*s.session);
  r.torn_tails = report.torn_tails;
  return r;
}

void Truncate(const std::string& path, uint64_t size) {
  REQUIRE(truncate(path.c_str(), static_cast<off_t>(size)) == 0);
}

}  // namespace

TEST_CASE("a log cut at every byte of its last request's records restores an acknowledged state",
          "[store][crash]") {
  TempDir dir;
  StoreOptions o;
  o.dir = dir.path;
  o.snapshot_min_bytes = 0;  // the log is the whole state here
  auto store = std::make_shared<SessionStore>(o);
  auto s = std::make_shared<Session>("s1", Config(), 1.0);
  store->Create(s.get(), "t");
  s->AddTransitions(Batch(15, 1), {});  // an automatic refit
  const std::string log = dir.path + "/sessions/s1/log-0.bin";
  const View before = ViewOf(*s);
  const uint64_t before_bytes = fs::file_size(log);
  // The last request: a batch (one transitions record) that triggers a refit (a model record).
  const PushResult r = s->AddTransitions(Batch(10, 2), {});
  REQUIRE(r.refit);
  const View after = ViewOf(*s);
  const uint64_t after_bytes = fs::file_size(log);
  const uint64_t transitions_end = before_bytes + kRecordHeaderBytes + 8 + 10 * 6 * 8;
  REQUIRE(transitions_end < after_bytes);
  // The batch stored and the refit not: what an automatic refit whose model could not be
  // written leaves too (the next push refits).
  View batch_only = after;
  batch_only.version = before.version;
  batch_only.coefficients = before.coefficients;
  for (uint64_t cut = before_bytes; cut <= after_bytes; ++cut) {
    CAPTURE(cut);
    const Restarted got =
        Restart(dir.path, [&](const std::string& d) { Truncate(d + "/log-0.bin", cut); });
    REQUIRE(got.sessions.count("s1") == 1);
    const View& v = got.sessions.at("s1");
    if (cut < transitions_end) {
      CHECK(v == before);
    } else if (cut < after_bytes) {
      CHECK(v == batch_only);
    } else {
      CHECK(v == after);
    }
    CHECK(got.torn_tails ==
          (cut == before_bytes || cut == transitions_end || cut == after_bytes ? 0u : 1u));
  }
}

TEST_CASE(
    "a snapshot cut at every byte while it was written, or renamed before its log, restores "
    "the state",
    "[store][crash]") {
  TempDir dir;
  FaultyFileOps ops;
  StoreOptions o;
  o.dir = dir.path;
  o.snapshot_min_bytes = 1;
  o.file_ops = &ops;
  auto store = std::make_shared<SessionStore>(o);
  auto s = std::make_shared<Session>("s1", Config(), 1.0);
  store->Create(s.get(), "t");
  const std::string sd = dir.path + "/sessions/s1";
  int seed = 0;
  while (!fs::exists(sd + "/snapshot-1.bin")) s->AddTransitions(Batch(6, ++seed), {});
  // The second compaction keeps generation 1's files (their removal fails), so that every
  // state a crash can leave can be made from a copy: generation 1's snapshot and log as they
  // were, and generation 2's snapshot as it was written.
  ops.Add(FaultOf(Op::kUnlink, EIO, "-1.bin", 0, -1));
  while (!fs::exists(sd + "/snapshot-2.bin")) s->AddTransitions(Batch(6, ++seed), {});
  const View state = ViewOf(*s);
  REQUIRE(fs::file_size(sd + "/log-2.bin") == kFileMagicBytes);
  const std::string snapshot = [&] {
    std::ifstream in(sd + "/snapshot-2.bin", std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  const auto older_only = [](const std::string& d) {
    fs::remove(d + "/snapshot-2.bin");
    fs::remove(d + "/log-2.bin");
  };
  // Being written: generation 1 is the state, whatever part of the temporary file exists.
  for (size_t cut = 0; cut <= snapshot.size(); cut += cut < 64 ? 1 : 7) {
    CAPTURE(cut);
    const Restarted got = Restart(dir.path, [&](const std::string& d) {
      older_only(d);
      std::ofstream(d + "/snapshot-2.bin.tmp", std::ios::binary) << snapshot.substr(0, cut);
    });
    CHECK(got.sessions.at("s1") == state);
  }
  // Renamed into place; the new log not yet created, created empty, or cut in its magic.
  for (int log_bytes = -1; log_bytes <= static_cast<int>(kFileMagicBytes); ++log_bytes) {
    CAPTURE(log_bytes);
    const Restarted got = Restart(dir.path, [&](const std::string& d) {
      if (log_bytes < 0) {
        fs::remove(d + "/log-2.bin");
      } else {
        Truncate(d + "/log-2.bin", static_cast<uint64_t>(log_bytes));
      }
    });
    CHECK(got.sessions.at("s1") == state);
  }
  // A new log kept without its snapshot's rename (possible only after a power loss): empty, it
  // stands for nothing.
  const Restarted got =
      Restart(dir.path, [&](const std::string& d) { fs::remove(d + "/snapshot-2.bin"); });
  CHECK(got.sessions.at("s1") == state);
  // A renamed snapshot that is damaged is refused, not half-read: with --fsync always or batch
  // it was synced before its rename, so this is damage, not a crash.
  CHECK_THROWS_WITH(
      Restart(dir.path,
              [&](const std::string& d) { Truncate(d + "/snapshot-2.bin", snapshot.size() - 3); }),
      Catch::Contains("snapshot-2.bin is damaged"));
}

}  // namespace sindyrl
