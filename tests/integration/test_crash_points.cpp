// A crash at every file operation of the journal: a child (store_crash_child: the daemon's
// store, registry and router, without sockets) runs the crash workload and SIGKILLs itself
// right after file operation N (or halfway through it when it is a write), for every N; then a
// real sindyrld starts on the directory it left, and what it serves is checked against what
// the child acknowledged before it died:
//   - every acknowledged session, and every acknowledged transition, is there;
//   - the request in flight is there whole or not at all (no partial record);
//   - the model is the one last served, or the one the request in flight fitted (equal to what
//     an uninterrupted run served at that version);
//   - the restarted daemon takes new writes.
// The boundaries (docs/operations.md, "Every crash point"): session creation (directory,
// config.json written, synced, renamed; the first log created and synced; directory syncs; the
// rename into place), record appends (write, fdatasync), snapshots (temporary file written,
// synced, renamed; the new log created; directory sync; old files unlinked), deletion (rename,
// directory sync, removal).

#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "../support/crash_workload.hpp"
#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

using Clock = std::chrono::steady_clock;

struct Ack {
  int status = 0;
  std::string id;
  json body;
};
struct ModelSeen {
  std::string session;
  int status = 0;
  json body;
};
struct ChildRun {
  std::vector<Ack> acks;               // one per acknowledged step, in order
  std::map<size_t, ModelSeen> models;  // by step: GET model after it
  std::optional<int> boundaries;       // set when the child ran to the end
};

ChildRun ReadAcks(const std::string& path) {
  ChildRun run;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string kind;
    ls >> kind;
    if (kind == "ack") {
      size_t step = 0;
      Ack a;
      ls >> step >> a.status >> a.id;
      std::string rest;
      std::getline(ls, rest);
      a.body = json::parse(rest);
      REQUIRE(step == run.acks.size());
      run.acks.push_back(a);
    } else if (kind == "model") {
      size_t step = 0;
      ModelSeen m;
      ls >> step >> m.session >> m.status;
      std::string rest;
      std::getline(ls, rest);
      m.body = json::parse(rest);
      run.models[step] = m;
    } else if (kind == "done") {
      int n = 0;
      ls >> n;
      run.boundaries = n;
    }
  }
  return run;
}

// Runs the child on `dir`; returns its exit status (137: killed as asked).
int RunChild(const std::string& dir, const std::string& fsync, int kill_at, const std::string& mode,
             const std::string& acks, const std::string& trace = "") {
  const std::string work = MakeTempDir();
  std::vector<std::string> args = {SINDYRL_CRASH_CHILD_PATH, dir,  fsync,
                                   std::to_string(kill_at),  mode, acks};
  if (!trace.empty()) args.push_back(trace);
  Process child(args, work);
  const int status = child.Wait(60.0);
  if (status != 0 && status != 128 + SIGKILL) {
    FAIL("the child exited " << status << ": " << ReadFile(work + "/stderr.log"));
  }
  RemoveDir(work);
  return status;
}

json WithoutSeconds(json model) {
  if (model.contains("fit")) model["fit"].erase("seconds");
  return model;
}

// The transitions (x, u, x_next) a session holds after these pushes: the last `capacity`.
json Held(const std::vector<json>& pushes, size_t capacity) {
  json all = json::array();
  for (const json& batch : pushes) {
    for (const json& t : batch) all.push_back({t["x"], t["u"], t["x_next"]});
  }
  json held = json::array();
  for (size_t i = all.size() > capacity ? all.size() - capacity : 0; i < all.size(); ++i) {
    held.push_back(all[i]);
  }
  return held;
}

json PushedBy(const CrashStep& s) {
  if (s.route == "/transitions") return s.body["transitions"];
  if (s.route == "/step") return json::array({s.body["transition"]});
  return json();
}

// How often a restart held the request in flight (its records, its model, its session), so
// that the test shows it met both outcomes.
struct Outcomes {
  int in_flight_kept = 0, in_flight_lost = 0, new_model = 0, created = 0, deleted = 0;
};

// What a restarted sindyrld on `dir` serves, checked against the child's acknowledgements;
// `full` is the uninterrupted run's models, by session name and version.
void CheckRestart(const std::string& dir, const std::string& fsync, const ChildRun& run,
                  const std::map<std::string, std::map<int, json>>& full, Outcomes* seen) {
  const std::vector<CrashStep> steps = CrashWorkload();
  const size_t acked = run.acks.size();
  const CrashStep* in_flight = acked < steps.size() ? &steps[acked] : nullptr;
  std::map<std::string, std::string> live;  // name → id
  std::map<std::string, std::vector<json>> pushes;
  std::map<std::string, const ModelSeen*> last_model;
  for (size_t i = 0; i < acked; ++i) {
    const CrashStep& s = steps[i];
    REQUIRE(run.acks[i].status == s.status);
    if (s.route.empty()) live[s.session] = run.acks[i].id;
    if (s.route == "delete") live.erase(s.session);
    if (!PushedBy(s).is_null()) pushes[s.session].push_back(PushedBy(s));
    if (run.models.count(i)) last_model[s.session] = &run.models.at(i);
  }

  Daemon d({"--data-dir", dir, "--fsync", fsync, "--snapshot-bytes", "1", "--log-level", "warn"});
  const Reply list = d.Get("/v1/sessions");
  REQUIRE(list.status == 200);
  std::map<std::string, std::string> served;  // id → name
  for (const json& s : list.body["sessions"]) served[s["id"]] = s["name"];
  for (const auto& [name, id] : live) {
    CAPTURE(name);
    const bool may_be_gone =
        in_flight && in_flight->route == "delete" && in_flight->session == name;
    if (!served.count(id)) {
      CHECK(may_be_gone);
      ++seen->deleted;
      continue;
    }
    served.erase(id);
    // Transitions: the acknowledged ones, and the request in flight whole or not at all.
    const Reply got = d.Get("/v1/sessions/" + id + "/transitions?limit=10000");
    REQUIRE(got.status == 200);
    json held = json::array();
    for (const json& t : got.body["transitions"]) held.push_back({t["x"], t["u"], t["x_next"]});
    const json without = Held(pushes[name], 30);
    std::vector<json> with_pushes = pushes[name];
    const bool pushing = in_flight && in_flight->session == name && !PushedBy(*in_flight).is_null();
    if (pushing) with_pushes.push_back(PushedBy(*in_flight));
    const bool has_in_flight = pushing && held == Held(with_pushes, 30) && held != without;
    CHECK((held == without || has_in_flight));
    if (pushing) ++(has_in_flight ? seen->in_flight_kept : seen->in_flight_lost);
    // The model: the one last served, or the in-flight request's fit (as an uninterrupted
    // run served it at that version), which needs the in-flight request's records.
    const Reply model = d.Get("/v1/sessions/" + id + "/model");
    REQUIRE(last_model.count(name));
    const ModelSeen& last = *last_model[name];
    if (model.status == last.status && model.body == last.body) continue;
    INFO("restarted model: " << model.text << "\nlast served: " << last.body.dump());
    REQUIRE(in_flight);
    CHECK(in_flight->session == name);
    REQUIRE(model.status == 200);
    const int version = model.body["version"];
    const int last_version = last.status == 200 ? last.body["version"].get<int>() : 0;
    CHECK(version == last_version + 1);
    REQUIRE(full.count(name));
    REQUIRE(full.at(name).count(version));
    CHECK(WithoutSeconds(model.body) == WithoutSeconds(full.at(name).at(version)));
    ++seen->new_model;
    if (in_flight->route == "/transitions") CHECK(has_in_flight);
  }
  // Anything else is the creation in flight, whole.
  for (const auto& [id, name] : served) {
    CAPTURE(id, name);
    CHECK((in_flight && in_flight->route.empty() && in_flight->session == name));
    ++seen->created;
    CHECK(d.Get("/v1/sessions/" + id + "/transitions").body["buffer_size"] == 0);
  }
  // And it takes new writes.
  for (const auto& [name, id] : live) {
    const Reply r =
        d.Post("/v1/sessions/" + id + "/transitions", {{"transitions", CrashTransitions(1, 99)}});
    CHECK((r.status == 200 || r.status == 404));
  }
  INFO(d.log());
  CHECK(d.log().find("error") == std::string::npos);
}

}  // namespace

TEST_CASE("a crash at every file operation of the journal loses nothing acknowledged",
          "[persistence][crash]") {
  const std::string fsync = GENERATE("always", "never");
  CAPTURE(fsync);
  const auto start = Clock::now();
  // The uninterrupted run: how many file operations, which are writes, and every model.
  const std::string scratch = MakeTempDir();
  const std::string full_dir = scratch + "/full", acks = scratch + "/acks",
                    trace = scratch + "/trace";
  REQUIRE(RunChild(full_dir, fsync, 0, "after", acks, trace) == 0);
  const ChildRun full_run = ReadAcks(acks);
  REQUIRE(full_run.boundaries);
  REQUIRE(full_run.acks.size() == CrashWorkload().size());
  std::map<std::string, std::map<int, json>> full;
  for (const auto& [step, m] : full_run.models) {
    if (m.status == 200) full[m.session][m.body["version"].get<int>()] = m.body;
  }
  std::vector<std::string> ops;
  {
    std::ifstream in(trace);
    std::string line;
    while (std::getline(in, line)) ops.push_back(line);
  }
  REQUIRE(static_cast<int>(ops.size()) == *full_run.boundaries);
  // Every kind of boundary occurs.
  for (const char* kind : {"mkdir", "create", "write", "fsync", "rename", "unlink", "rmdir"}) {
    CAPTURE(kind);
    CHECK(std::any_of(ops.begin(), ops.end(),
                      [&](const std::string& op) { return op.rfind(kind, 0) == 0; }));
  }
  if (fsync == "always") {
    CHECK(std::any_of(ops.begin(), ops.end(),
                      [](const std::string& op) { return op.rfind("fdatasync", 0) == 0; }));
  }

  int crashes = 0;
  Outcomes seen;
  for (const std::string mode : {"after", "torn"}) {
    for (int n = 1; n <= *full_run.boundaries; ++n) {
      if (mode == "torn" && ops[static_cast<size_t>(n - 1)].rfind("write", 0) != 0) continue;
      CAPTURE(mode, n, ops[static_cast<size_t>(n - 1)]);
      const std::string dir = scratch + "/run", run_acks = scratch + "/run-acks";
      RemoveDir(dir);
      std::remove(run_acks.c_str());
      REQUIRE(RunChild(dir, fsync, n, mode, run_acks) == 128 + SIGKILL);
      const ChildRun run = ReadAcks(run_acks);
      REQUIRE_FALSE(run.boundaries);
      CheckRestart(dir, fsync, run, full, &seen);
      ++crashes;
    }
  }
  RemoveDir(scratch);
  std::printf(
      "crash points (--fsync %s): %d file operations, %d crashes, each restarted and checked, "
      "in %.1f s; the push in flight kept %d times and lost %d, its new model kept %d, the "
      "creation in flight kept %d, the deletion in flight done %d\n",
      fsync.c_str(), *full_run.boundaries, crashes,
      std::chrono::duration<double>(Clock::now() - start).count(), seen.in_flight_kept,
      seen.in_flight_lost, seen.new_model, seen.created, seen.deleted);
  // Both outcomes of a request in flight occurred, or the test did not test them.
  CHECK(seen.in_flight_kept > 0);
  CHECK(seen.in_flight_lost > 0);
  CHECK(seen.new_model > 0);
  CHECK(seen.created > 0);
  CHECK(seen.deleted > 0);
}
