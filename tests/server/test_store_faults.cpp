// The store (server/store/) under failing writes, by fault injection in its file operations
// (tests/support/faulty_file_ops.hpp): a record that cannot be written or synced is refused
// whole and changes nothing; a log that can no longer be trusted (a failed sync, a cut that
// failed) is rewritten from memory before the next change; a snapshot, a creation or a deletion
// that fails at any of its file operations leaves what a restart serves equal to what was
// acknowledged; and a failure at every boundary of a workload, one at a time, loses and
// duplicates nothing. "Restart" is SessionStore::LoadAll on a copy of the directory, the code
// sindyrld runs before it binds.

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "../support/faulty_file_ops.hpp"
#include "app/request_gate.hpp"
#include "app/router.hpp"
#include "store/session_store.hpp"
#include "store/storage_failures.hpp"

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
    std::string tmpl = (base / "sindyrl-faults-XXXXXX").string();
    REQUIRE(mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

SessionConfig SmallConfig() {
  SessionConfig c;
  c.state_names = {"p", "v"};
  c.action_names = {"u"};
  c.dt = 0.05;
  c.u_low = Eigen::VectorXd::Constant(1, -1.0);
  c.u_high = Eigen::VectorXd::Constant(1, 1.0);
  c.model.kind = *ParseModelKind("sindy");
  c.model.library.polynomial_degree = 2;
  c.buffer_capacity = 60;  // wraps, and a full buffer is 2880 bytes: snapshots come soon
  c.refit.every = 20;
  c.refit.window = 60;
  c.refit.min_samples = 20;
  c.planner.horizon = 5;
  c.planner.population = 16;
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

// What a client can see of a session, compared exactly (bitwise for the numbers).
struct View {
  std::vector<double> rows;  // x, u, x_next, t of every stored transition
  int64_t total_pushed = 0;
  int64_t version = 0;
  std::vector<int64_t> history;
  std::vector<double> coefficients;
  bool operator==(const View&) const = default;
};

View ViewOf(const Session& s) {
  View v;
  for (const Transition& tr : s.ReadTransitions(0, 1 << 20).transitions) {
    v.rows.insert(v.rows.end(), tr.x.data(), tr.x.data() + tr.x.size());
    v.rows.insert(v.rows.end(), tr.u.data(), tr.u.data() + tr.u.size());
    v.rows.insert(v.rows.end(), tr.x_next.data(), tr.x_next.data() + tr.x_next.size());
    v.rows.push_back(tr.t);
  }
  v.total_pushed = s.total_pushed();
  v.version = s.model_version();
  for (const SnapshotPtr& m : s.history()) v.history.push_back(m->version);
  if (const SnapshotPtr m = s.current_model()) {
    const Eigen::MatrixXd& c = m->sparse()->coefficients();
    v.coefficients.assign(c.data(), c.data() + c.size());
  }
  return v;
}

std::ostream& operator<<(std::ostream& os, const View& v) {
  return os << "{" << v.rows.size() / 6 << " rows, pushed " << v.total_pushed << ", version "
            << v.version << ", " << v.history.size() << " in history}";
}

// What a restarted daemon would serve: the sessions loaded from a copy of the directory as
// it is now (loading may cut torn tails and remove leftovers: not in the live directory).
std::map<std::string, View> Restart(const std::string& dir) {
  TempDir copy;
  fs::copy(dir, copy.path, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  StoreOptions o;
  o.dir = copy.path;
  o.fsync = FsyncPolicy::kNever;  // what is loaded does not depend on it; the test's time does
  SessionStore store(o);
  LoadReport report;
  std::map<std::string, View> out;
  for (const StoredSession& s : store.LoadAll(&report)) out[s.session->id()] = ViewOf(*s.session);
  return out;
}

std::vector<std::string> Names(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename());
  std::sort(names.begin(), names.end());
  return names;
}

struct Fixture {
  TempDir dir;
  FaultyFileOps ops;
  std::shared_ptr<SessionStore> store;

  explicit Fixture(FsyncPolicy fsync = FsyncPolicy::kAlways, uint64_t snapshot_bytes = 1u << 20,
                   int batch_ms = 20) {
    StoreOptions o;
    o.dir = dir.path;
    o.fsync = fsync;
    o.snapshot_min_bytes = snapshot_bytes;
    o.batch_ms = batch_ms;
    o.file_ops = &ops;
    store = std::make_shared<SessionStore>(o);
  }
  std::shared_ptr<Session> NewSession(const std::string& id) {
    auto s = std::make_shared<Session>(id, SmallConfig(), 1.0);
    store->Create(s.get(), "t");
    return s;
  }
  std::string SessionDir(const std::string& id) const { return dir.path + "/sessions/" + id; }
};

// Runs f, which must fail with storage_unavailable and a message holding `words`.
void RequireStorageError(const std::function<void()>& f, const std::string& words) {
  try {
    f();
    FAIL("no error");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kStorageUnavailable);
    CHECK_THAT(e.what(), Catch::Contains(words));
  }
}

uint64_t Failures(store::StorageOperation op) {
  return store::StorageFailureCounts()[static_cast<size_t>(op)];
}

}  // namespace

TEST_CASE("a push whose record cannot be stored is refused whole, and the next one is stored",
          "[store][faults]") {
  struct Case {
    const char* what;
    std::vector<sindyrl_test::Fault> faults;
    bool rewrite;  // the log can no longer be trusted: the next change rewrites the files
    const char* words;
  };
  const Case c = GENERATE(
      Case{"ENOSPC", {FaultOf(Op::kWrite, ENOSPC, "log-")}, false, "the data directory is full"},
      Case{"a short write, then ENOSPC",
           {FaultOf(Op::kWrite, ENOSPC, "log-", 0, 1, 30)},
           false,
           "the data directory is full"},
      Case{"EDQUOT", {FaultOf(Op::kWrite, EDQUOT, "log-")}, false, "disk quota"},
      Case{"EIO from fdatasync", {FaultOf(Op::kDataSync, EIO, "log-")}, true, "disk failed"},
      Case{"a short write whose cut fails too",
           {FaultOf(Op::kWrite, EIO, "log-", 0, 1, 30), FaultOf(Op::kTruncate, EIO)},
           true,
           "disk failed"});
  CAPTURE(c.what);
  Fixture f;
  auto s = f.NewSession("s1");
  s->AddTransitions(Batch(30, 1), {});  // 30 stored, one automatic refit
  const View before = ViewOf(*s);
  REQUIRE(before.version == 1);
  const uint64_t failures = Failures(store::StorageOperation::kAppend);
  for (const auto& fault : c.faults) f.ops.Add(fault);
  RequireStorageError([&] { s->AddTransitions(Batch(5, 2), {}); }, c.words);
  CHECK(ViewOf(*s) == before);
  CHECK(Restart(f.dir.path)["s1"] == before);
  CHECK(Failures(store::StorageOperation::kAppend) == failures + 1);
  // While the disk still fails, every change fails (a log that must be rewritten: the rewrite
  // is tried first, and fails).
  f.ops.Clear();
  f.ops.Add(FaultOf(Op::kWrite, ENOSPC, "", 0, -1));
  const char* still = c.rewrite ? "takes no change until" : "the data directory is full";
  RequireStorageError([&] { s->AddTransitions(Batch(5, 2), {}); }, still);
  RequireStorageError([&] { s->Refit(); }, still);
  CHECK(ViewOf(*s) == before);
  CHECK(Restart(f.dir.path)["s1"] == before);
  // Once writes succeed again the session heals by itself.
  f.ops.Clear();
  const PushResult r = s->AddTransitions(Batch(5, 2), {});
  CHECK(r.accepted == 5);
  const View after = ViewOf(*s);
  CHECK(after.total_pushed == 35);
  CHECK(Restart(f.dir.path)["s1"] == after);
  if (c.rewrite) {
    CHECK(Names(f.SessionDir("s1")) ==
          std::vector<std::string>{"config.json", "log-1.bin", "snapshot-1.bin"});
  } else {
    CHECK(Names(f.SessionDir("s1")) == std::vector<std::string>{"config.json", "log-0.bin"});
  }
  // And it goes on as a session that never failed: the same state as one fed the same
  // acknowledged batches.
  Session reference("s1", SmallConfig(), 1.0);
  reference.AddTransitions(Batch(30, 1), {});
  reference.AddTransitions(Batch(5, 2), {});
  CHECK(ViewOf(reference) == after);
}

TEST_CASE("a model that cannot be stored: refit is refused, an automatic refit waits",
          "[store][faults]") {
  Fixture f;
  auto s = f.NewSession("s1");
  s->AddTransitions(Batch(19, 1), {});
  // The next push makes a refit due: its transitions are stored, its model record is not.
  f.ops.Add(FaultOf(Op::kWrite, ENOSPC, "log-", 1));
  const PushResult r = s->AddTransitions(Batch(3, 2), {});
  CHECK(r.accepted == 3);
  CHECK_FALSE(r.refit);
  CHECK(s->model_version() == 0);
  CHECK(Restart(f.dir.path)["s1"] == ViewOf(*s));
  f.ops.Add(FaultOf(Op::kWrite, ENOSPC, "log-"));
  RequireStorageError([&] { s->Refit(); }, "the data directory is full");
  CHECK(s->model_version() == 0);
  CHECK(s->AddTransitions(Batch(1, 3), {}).refit);  // still due, and the disk has room again
  CHECK(s->model_version() == 1);
  CHECK(Restart(f.dir.path)["s1"] == ViewOf(*s));
}

TEST_CASE("a failed --fsync batch sync: the session's files are rewritten before its next change",
          "[store][faults]") {
  Fixture f(FsyncPolicy::kBatch, 1u << 20, 2);
  auto s = f.NewSession("s1");
  s->AddTransitions(Batch(30, 1), {});
  const uint64_t flush_failures = Failures(store::StorageOperation::kFlush);
  f.ops.Add(FaultOf(Op::kDataSync, EIO, "log-0.bin"));
  s->AddTransitions(Batch(5, 2), {});  // acknowledged, but its background sync fails
  const auto start = std::chrono::steady_clock::now();
  while (Failures(store::StorageOperation::kFlush) == flush_failures &&
         std::chrono::steady_clock::now() - start < std::chrono::seconds(10)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  REQUIRE(Failures(store::StorageOperation::kFlush) == flush_failures + 1);
  // The next change first writes everything acknowledged (the 35) into a synced snapshot.
  s->AddTransitions(Batch(5, 3), {});
  CHECK(Names(f.SessionDir("s1")) ==
        std::vector<std::string>{"config.json", "log-1.bin", "snapshot-1.bin"});
  const View now = ViewOf(*s);
  CHECK(now.total_pushed == 40);
  CHECK(Restart(f.dir.path)["s1"] == now);
}

TEST_CASE("a snapshot that fails at any step leaves the session whole, and a later one succeeds",
          "[store][faults]") {
  struct Step {
    const char* what;
    sindyrl_test::Fault fault;
    bool rolled_forward;  // failed after the snapshot was renamed into place
  };
  const Step step = GENERATE(
      Step{"creating the temporary file", FaultOf(Op::kCreate, ENOSPC, "snapshot-1.bin.tmp"),
           false},
      Step{"writing it", FaultOf(Op::kWrite, ENOSPC, "snapshot-1.bin.tmp", 0, 1, 100), false},
      Step{"syncing it", FaultOf(Op::kSync, EIO, "snapshot-1.bin.tmp"), false},
      Step{"renaming it", FaultOf(Op::kRename, EIO, "snapshot-1.bin.tmp"), false},
      Step{"creating the new log", FaultOf(Op::kCreate, ENOSPC, "log-1.bin"), true},
      Step{"writing the new log's magic", FaultOf(Op::kWrite, ENOSPC, "log-1.bin"), true},
      Step{"syncing the new log", FaultOf(Op::kDataSync, EIO, "log-1.bin"), true},
      // The directory is opened by its own path: the only fsync of "sessions/s1" after the
      // temporary file's.
      Step{"syncing the directory", FaultOf(Op::kSync, EIO, "sessions/s1", 1), true},
      Step{"removing the old log", FaultOf(Op::kUnlink, EIO, "log-0.bin"), false});
  CAPTURE(step.what);
  Fixture f(FsyncPolicy::kAlways, 1);
  auto s = f.NewSession("s1");
  f.ops.Add(step.fault);
  const uint64_t failures = Failures(store::StorageOperation::kSnapshot);
  // The log passes a full buffer's 2880 bytes after some 60 transitions: the snapshot is
  // tried after that push, which is acknowledged whatever the snapshot does.
  int pushes = 0;
  while (!f.ops.Fired() && pushes < 40) {
    s->AddTransitions(Batch(4, 100 + pushes), {});
    ++pushes;
    CHECK(Restart(f.dir.path)["s1"] == ViewOf(*s));
  }
  REQUIRE(f.ops.Fired());
  const bool counted = std::string(step.what) != "removing the old log";
  CHECK(Failures(store::StorageOperation::kSnapshot) == failures + (counted ? 1 : 0));
  if (step.rolled_forward) {
    // The snapshot is the state now; the files are rewritten before the next change.
    CHECK(fs::exists(f.SessionDir("s1") + "/snapshot-1.bin"));
  } else if (counted) {
    CHECK(Names(f.SessionDir("s1")) == std::vector<std::string>{"config.json", "log-0.bin"});
  }
  f.ops.Clear();
  for (int i = 0; i < 30; ++i) s->AddTransitions(Batch(4, 200 + i), {});
  const View now = ViewOf(*s);
  CHECK(now.total_pushed == 4 * (pushes + 30));
  CHECK(Restart(f.dir.path)["s1"] == now);
  // Compaction works again: one snapshot and its log, nothing older.
  const auto names = Names(f.SessionDir("s1"));
  REQUIRE(names.size() == 3);
  CHECK(names[1].rfind("log-", 0) == 0);
  CHECK(names[2].rfind("snapshot-", 0) == 0);
}

TEST_CASE("a creation that fails at any of its file operations leaves nothing behind",
          "[store][faults]") {
  int boundaries = 0;
  {
    Fixture f;
    const int start = f.ops.boundaries();
    f.NewSession("s0");
    boundaries = f.ops.boundaries() - start;
  }
  REQUIRE(boundaries >= 10);
  for (int k = 1; k <= boundaries; ++k) {
    CAPTURE(k);
    Fixture f;
    f.ops.trace = true;
    const uint64_t failures = Failures(store::StorageOperation::kCreate);
    f.ops.FailAt(k, k % 2 ? EIO : ENOSPC);
    RequireStorageError([&] { f.NewSession("s1"); }, "no session was created");
    CAPTURE(f.ops.log);
    CHECK(Failures(store::StorageOperation::kCreate) == failures + 1);
    CHECK(Names(f.dir.path + "/sessions").empty());
    CHECK(Restart(f.dir.path).empty());
    f.NewSession("s2");  // and the next creation works
    CHECK(Restart(f.dir.path).count("s2") == 1);
  }
}

TEST_CASE("a deletion that cannot be made durable keeps the session, and one that can is final",
          "[store][faults]") {
  int boundaries = 0;
  {
    Fixture f;
    auto s = f.NewSession("s0");
    s->AddTransitions(Batch(30, 1), {});
    const int start = f.ops.boundaries();
    f.store->Remove("s0");
    boundaries = f.ops.boundaries() - start;
  }
  REQUIRE(boundaries >= 3);
  int refused = 0;
  for (int k = 1; k <= boundaries; ++k) {
    CAPTURE(k);
    Fixture f;
    f.ops.trace = true;
    auto s = f.NewSession("s1");
    s->AddTransitions(Batch(30, 1), {});
    f.ops.FailAt(k, EIO);
    bool kept = false;
    try {
      f.store->Remove("s1");
    } catch (const Error& e) {
      CHECK(e.code() == ErrorCode::kStorageUnavailable);
      CHECK_THAT(e.what(), Catch::Contains("the session is kept as it was"));
      kept = true;
      ++refused;
    }
    CAPTURE(f.ops.log);
    if (kept) {
      // Whole: it takes changes, and a restart serves them.
      CHECK(s->AddTransitions(Batch(5, 2), {}).accepted == 5);
      CHECK(Restart(f.dir.path)["s1"] == ViewOf(*s));
    } else {
      CHECK(Restart(f.dir.path).empty());
      try {
        s->AddTransitions(Batch(5, 2), {});
        FAIL("a deleted session took a change");
      } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::kNotFound);
      }
    }
  }
  CHECK(refused == 2);  // the rename and the directory sync; the removals after are cleanup
}

TEST_CASE(
    "a failure at each file operation of a workload, one at a time, loses nothing acknowledged",
    "[store][faults]") {
  const FsyncPolicy fsync = GENERATE(FsyncPolicy::kAlways, FsyncPolicy::kNever);
  CAPTURE(FsyncPolicyName(fsync));
  // Creations, pushes with automatic refits, snapshots, refits and a deletion; each step
  // either fails with storage_unavailable or is acknowledged.
  struct World {
    Fixture* f;
    std::map<std::string, std::shared_ptr<Session>> live;
    std::map<std::string, std::vector<std::vector<Transition>>> acknowledged;
  };
  using StepFn = std::function<void(World&)>;
  const auto create = [](std::string id) {
    return StepFn([id](World& w) { w.live[id] = w.f->NewSession(id); });
  };
  const auto push = [](std::string id, int n, int seed) {
    return StepFn([=](World& w) {
      if (!w.live.count(id)) return;
      w.live[id]->AddTransitions(Batch(n, seed), {});
      w.acknowledged[id].push_back(Batch(n, seed));
    });
  };
  const auto refit = [](std::string id) {
    return StepFn([=](World& w) {
      if (w.live.count(id)) w.live[id]->Refit();
    });
  };
  const auto remove = [](std::string id) {
    return StepFn([=](World& w) {
      if (!w.live.count(id)) return;
      w.f->store->Remove(id);
      w.live.erase(id);
    });
  };
  std::vector<StepFn> steps = {
      create("a"),      push("a", 12, 1), push("a", 12, 2), refit("a"),      create("b"),
      push("b", 25, 3), push("a", 30, 4), remove("b"),      push("a", 9, 5), create("c"),
      push("c", 21, 6), push("a", 25, 7), refit("c"),       push("a", 30, 8)};
  const auto run = [&](Fixture& f, int fail_at, int* failed) {
    World w{&f, {}, {}};
    if (fail_at > 0) f.ops.FailAt(fail_at, fail_at % 2 ? EIO : ENOSPC);
    for (const StepFn& step : steps) {
      try {
        step(w);
      } catch (const Error& e) {
        // A refit of a session whose one push failed may lack samples: not a storage error.
        if (e.code() == ErrorCode::kNotReady && *failed > 0) continue;
        REQUIRE(e.code() == ErrorCode::kStorageUnavailable);
        ++*failed;
      }
    }
    return w;
  };
  int boundaries = 0;
  {
    Fixture f(fsync, 1);
    int failed = 0;
    run(f, 0, &failed);
    REQUIRE(failed == 0);
    boundaries = f.ops.boundaries();
  }
  std::printf("store faults (--fsync %s): a failure injected at each of %d file operations\n",
              FsyncPolicyName(fsync), boundaries);
  for (int k = 1; k <= boundaries; ++k) {
    CAPTURE(k);
    Fixture f(fsync, 1);
    f.ops.trace = true;
    int failed = 0;
    const World w = run(f, k, &failed);
    CAPTURE(f.ops.log);
    // One failure fails at most its own request; the session heals before the next.
    CHECK(failed <= 1);
    const std::map<std::string, View> restarted = Restart(f.dir.path);
    CHECK(restarted.size() == w.live.size());
    for (const auto& [id, session] : w.live) {
      CAPTURE(id);
      const View memory = ViewOf(*session);
      // Memory holds exactly the acknowledged transitions...
      Session reference(id, SmallConfig(), 1.0);
      for (const auto& batch : w.acknowledged.count(id) ? w.acknowledged.at(id)
                                                        : std::vector<std::vector<Transition>>{}) {
        reference.AddTransitions(batch, {});
      }
      CHECK(memory.rows == ViewOf(reference).rows);
      CHECK(memory.total_pushed == ViewOf(reference).total_pushed);
      // ... and a restart serves exactly what memory holds, models included.
      REQUIRE(restarted.count(id) == 1);
      CHECK(restarted.at(id) == memory);
    }
  }
}

TEST_CASE("through the router: 507 storage_unavailable, reads go on, /metrics counts it",
          "[store][faults]") {
  Fixture f;
  RegistryOptions ro;
  ro.store = f.store;
  SessionRegistry registry(ro);
  Metrics metrics;
  Api api(&registry, &metrics);
  Router router(&api, &metrics, &registry);
  const auto send = [&](const std::string& method, const std::string& path,
                        const std::string& body = "") {
    HttpRequest r;
    r.method = method;
    r.path = path;
    r.body = body;
    r.content_length = body.size();
    r.tenant = kAnonymousTenant;
    router.Match(r);
    return router.Handle(r);
  };
  const std::string config = R"({"state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
    "action_bounds": {"low": [-1], "high": [1]}, "cost": {"terms": [{"state": "p"}]}})";
  const HttpResponse created = send("POST", "/v1/sessions", config);
  REQUIRE(created.status == 201);
  const std::string id = nlohmann::json::parse(created.body)["id"];
  const std::string push = R"({"transitions": [{"x": [0, 1], "u": [0.5], "x_next": [0.1, 1.05]}]})";
  REQUIRE(send("POST", "/v1/sessions/" + id + "/transitions", push).status == 200);

  f.ops.Add(FaultOf(Op::kWrite, ENOSPC, "", 0, -1));
  const HttpResponse refused = send("POST", "/v1/sessions/" + id + "/transitions", push);
  CHECK(refused.status == 507);
  const auto body = nlohmann::json::parse(refused.body);
  CHECK(body["error"]["code"] == "storage_unavailable");
  CHECK_THAT(body["error"]["message"].get<std::string>(),
             Catch::StartsWith("the data directory is full (No space left on device)") &&
                 Catch::Contains("nothing of this request was stored") &&
                 !Catch::Contains(f.dir.path));  // no server path to the client
  CHECK(send("POST", "/v1/sessions", config).status == 507);
  CHECK(send("GET", "/v1/sessions").status == 200);
  CHECK(nlohmann::json::parse(send("GET", "/v1/sessions/" + id).body)["buffer_size"] == 1);
  CHECK(send("POST", "/v1/sessions/" + id + "/act", R"({"x": [0, 1]})").status == 200);
  const std::string exposition = send("GET", "/metrics").body;
  CHECK_THAT(exposition, Catch::Contains("# TYPE sindyrld_storage_failures_total counter"));
  CHECK_THAT(exposition, Catch::Contains("sindyrld_storage_failures_total{operation=\"create\"}"));
  f.ops.Clear();
  CHECK(send("POST", "/v1/sessions/" + id + "/transitions", push).status == 200);
  CHECK(nlohmann::json::parse(send("GET", "/v1/sessions/" + id).body)["buffer_size"] == 2);
}

}  // namespace sindyrl
