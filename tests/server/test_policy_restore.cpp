// A dyna session's policy through SessionStore without a daemon: a store loaded again serves
// the policy it stored, from the log or from a snapshot, and refuses a damaged policy record.

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "../support/dyna_store_fixture.hpp"
#include "codec/session_config_codec.hpp"
#include "store/policy_codec.hpp"
#include "store/session_store.hpp"
#include "store/store_format.hpp"

namespace sindyrl {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using namespace dyna_store_test;

// The policy records in the files of `dir` whose names start with `prefix`.
size_t PolicyRecords(const std::string& dir, std::string_view prefix, std::string_view magic) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename();
    if (name.rfind(prefix, 0) == 0) n += Records(e.path(), magic, store::kPolicy).size();
  }
  return n;
}

TEST_CASE("a store loaded again serves the policy it stored, from the log or from a snapshot",
          "[store][dyna]") {
  const bool compact = GENERATE(false, true);
  CAPTURE(compact);
  TempDir dir;
  StoreOptions o;
  o.dir = dir.path;
  o.fsync = FsyncPolicy::kNever;
  o.snapshot_min_bytes = compact ? 1 : 0;
  SessionConfig config = DynaConfig();
  config.buffer_capacity = 10;  // a snapshot once the log outgrows ten transitions
  const std::string files = dir.path + "/sessions/s1";
  PolicyPtr before;
  {
    SessionStore store(o);
    auto s = std::make_shared<Session>("s1", config, 1.0);
    store.Create(s.get(), "t");
    s->AddTransitions(Transitions(40), {});
    s->Refit();
    s->Refit();
    s->AddTransitions(Transitions(40), {});  // compacts the log holding the policy
    before = s->policy();
    REQUIRE(before);
    REQUIRE(before->version == 2);
  }
  if (compact) {
    CHECK(PolicyRecords(files, "log-", store::kLogMagic) == 0);
    CHECK(PolicyRecords(files, "snapshot-", store::kSnapshotMagic) == 1);
  } else {
    CHECK(PolicyRecords(files, "log-", store::kLogMagic) == 2);
  }
  {
    SessionStore store(o);
    LoadReport report;
    const std::vector<StoredSession> loaded = store.LoadAll(&report);
    REQUIRE(loaded.size() == 1);
    const PolicyPtr after = loaded[0].session->policy();
    REQUIRE(after);
    CHECK(store::EncodePolicy(*after) == store::EncodePolicy(*before));
    CHECK(loaded[0].session->activity().Latest().policy_version == 2);
    // A snapshot of the restored session keeps it, though no policy was trained since.
    loaded[0].session->AddTransitions(Transitions(40), {});
  }
  CHECK(PolicyRecords(files, "log-", store::kLogMagic) +
            PolicyRecords(files, "snapshot-", store::kSnapshotMagic) ==
        (compact ? 1u : 2u));

  // A policy record that does not decode stops the load, naming the file, as a model's does.
  std::string log;
  for (const auto& e : fs::directory_iterator(files)) {
    if (store::Generation(e.path().filename(), "log-")) log = e.path();
  }
  REQUIRE_FALSE(log.empty());
  RecordLog::OpenAt(log, fs::file_size(log), false)->Append(store::kPolicy, "\x01junk", false);
  SessionStore store(o);
  LoadReport report;
  try {
    store.LoadAll(&report);
    FAIL("the damaged record was loaded");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kInternal);
    CHECK_THAT(e.what(), Catch::Contains(log));
  }
}

}  // namespace
}  // namespace sindyrl
