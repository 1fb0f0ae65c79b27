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

#include "../support/dyna_store_fixture.hpp"
#include "codec/session_config_codec.hpp"
#include "store/file_journal.hpp"
#include "store/policy_codec.hpp"
#include "store/store_format.hpp"

namespace sindyrl {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using namespace dyna_store_test;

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
