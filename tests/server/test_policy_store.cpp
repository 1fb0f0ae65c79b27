// A dyna session's policy in the store, without a daemon: each trained policy appended to the
// log as a kPolicy record, and the newest one written into every snapshot, so compaction keeps
// it (a store loaded again: test_policy_restore.cpp; the restart through HTTP:
// tests/integration/test_dyna_persistence.cpp).

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "codec/session_config_codec.hpp"
#include "store/file_journal.hpp"
#include "store/policy_codec.hpp"
#include "store/store_format.hpp"

namespace sindyrl {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct TempDir {
  std::string path;
  TempDir() {
    const fs::path base = fs::is_directory("/dev/shm") ? "/dev/shm" : fs::temp_directory_path();
    std::string tmpl = (base / "sindyrl-policy-XXXXXX").string();
    REQUIRE(mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// A double integrator learned by a linear model; the policy trained in the publishing call.
SessionConfig DynaConfig() {
  SessionConfig c = ParseSessionConfig(json::parse(R"({
    "state_names": ["p", "v"], "action_names": ["u"], "dt": 0.1,
    "action_bounds": {"low": [-1], "high": [1]},
    "model": {"library": {"polynomial_degree": 1}},
    "refit": {"every": 0, "window": 0, "min_samples": 0},
    "planner": {"horizon": 5, "population": 16},
    "cost": {"terms": [{"state": "p"}, {"state": "v", "weight": 0.1}]}})"),
                                       ConfigSource::kRequest);
  c.agent.kind = AgentKind::kDyna;
  DynaOptions& d = c.agent.dyna;
  d.train = DynaOptions::Train::kSync;
  d.steps_per_fit = 200;
  d.trainer.kind = PolicyTrainerOptions::Kind::kGradient;
  d.trainer.policy.hidden = {8};
  d.trainer.rollout_length = 20;
  d.trainer.gradient.horizon = 10;
  d.trainer.gradient.batch = 8;
  d.sparse.samples = 200;  // the library: the default's, degree 3
  REQUIRE_FALSE(c.Validate().has_value());
  return c;
}

std::vector<Transition> Transitions(int n) {
  std::vector<Transition> out;
  for (int i = 0; i < n; ++i) {
    Transition tr;
    const double p = std::sin(0.7 * i), v = std::cos(1.3 * i), u = std::sin(0.31 * i + 1);
    tr.x = Eigen::Vector2d(p, v);
    tr.u = Eigen::VectorXd::Constant(1, u);
    tr.x_next = Eigen::Vector2d(p + 0.1 * v, v + 0.1 * u);
    out.push_back(tr);
  }
  return out;
}

// The payloads of a file's records of `type`, in order.
std::vector<std::string> Records(const std::string& path, std::string_view magic, uint8_t type) {
  std::vector<std::string> out;
  ScanRecords(path, magic, [&](uint8_t t, std::string_view p) {
    if (t == type) out.emplace_back(p);
  });
  return out;
}

struct Journaled {
  TempDir dir;
  SessionConfig config = DynaConfig();
  std::shared_ptr<store::FileJournal> journal;
  Session session{"s", config, 1.0};

  explicit Journaled(uint64_t snapshot_bytes) {
    journal = std::make_shared<store::FileJournal>(
        dir.path, "s", session.config(), store::JournalOptions{FsyncPolicy::kNever, snapshot_bytes},
        nullptr, 0, RecordLog::Create(dir.path + "/" + store::LogName(0), store::kLogMagic, false),
        0);
    session.set_journal(journal);
  }
};

TEST_CASE("each trained policy is appended to the log as a policy record", "[store][dyna]") {
  Journaled j(0);  // never compacted
  j.session.AddTransitions(Transitions(40), {});
  j.session.Refit();
  j.session.Refit();
  const PolicyPtr p = j.session.policy();
  REQUIRE(p);
  REQUIRE(p->version == 2);
  const std::vector<std::string> records =
      Records(j.dir.path + "/" + store::LogName(0), store::kLogMagic, store::kPolicy);
  REQUIRE(records.size() == 2);
  CHECK(records.back() == store::EncodePolicy(*p));
  CHECK(store::DecodePolicy(records.front(), j.config, "log")->version == 1);
  // A deleted session's journal refuses the policy as it refuses the rest.
  j.journal->Close();
  CHECK_THROWS_AS(j.journal->Policy(*p), Error);
}

TEST_CASE("a snapshot keeps the newest policy after the models, and so does a restored one",
          "[store][dyna]") {
  Journaled j(0);
  j.session.AddTransitions(Transitions(40), {});
  j.session.Refit();
  const PolicyPtr p = j.session.policy();
  REQUIRE(p);
  // What the session hands a compaction (its buffer is its own: any will do here).
  j.journal->Snapshot(ReplayBuffer(2, 1, 10), j.session.history());
  const std::string snapshot = j.dir.path + "/" + store::SnapshotName(1);
  std::vector<uint8_t> types;
  ScanRecords(snapshot, store::kSnapshotMagic,
              [&](uint8_t t, std::string_view) { types.push_back(t); });
  REQUIRE(types.size() == 4);  // header, the model, the policy, end
  CHECK(types[types.size() - 3] == store::kModel);
  CHECK(types[types.size() - 2] == store::kPolicy);
  CHECK(types.back() == store::kSnapshotEnd);
  CHECK(Records(snapshot, store::kSnapshotMagic, store::kPolicy) ==
        std::vector<std::string>{store::EncodePolicy(*p)});

  // A journal given the stored record (a restarted session's) writes it into its snapshots
  // before any policy is trained again.
  TempDir other;
  store::FileJournal restored(
      other.path, "s", j.config, store::JournalOptions{FsyncPolicy::kNever, 1}, nullptr, 0,
      RecordLog::Create(other.path + "/" + store::LogName(0), store::kLogMagic, false), 0);
  restored.SetStoredPolicy(store::EncodePolicy(*p));
  restored.Snapshot(ReplayBuffer(2, 1, 10), {});
  CHECK(Records(other.path + "/" + store::SnapshotName(1), store::kSnapshotMagic, store::kPolicy) ==
        std::vector<std::string>{store::EncodePolicy(*p)});
}

}  // namespace
}  // namespace sindyrl
