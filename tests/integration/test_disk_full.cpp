// A data directory on a file system that really fills up: a 256 KiB tmpfs, and ext4 in a 2 MiB
// file on a loop device (real fsyncs, delayed allocation). Pushes until the disk is full, then
// fills what is left: requests that need the disk get 507 storage_unavailable and store nothing,
// reads and the other session go on, a creation leaves nothing behind; once space is freed the
// same daemon takes writes again, and a restart serves exactly what was acknowledged.
//
// Mounting needs root. CI runs as root: there a mount that fails fails the test, loudly. A
// process that is not root (geteuid() != 0) cannot mount, and the test says so and passes
// without running (Catch2 v2 has no skip).

#include <sys/mount.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

namespace fs = std::filesystem;

// Runs a shell command; returns its exit status and puts stdout + stderr in *output.
int Shell(const std::string& command, std::string* output) {
  output->clear();
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  REQUIRE(pipe != nullptr);
  char buf[4096];
  size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) output->append(buf, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A small file system mounted on a temporary directory for the test's life.
class SmallDisk {
 public:
  explicit SmallDisk(const std::string& kind) : dir_(MakeTempDir()) {
    std::string out;
    std::string command;
    if (kind == "tmpfs") {
      command = "mount -t tmpfs -o size=256k,mode=0755 sindyrl-test " + dir_;
    } else {
      image_ = dir_ + ".img";
      command = "truncate -s 2M " + image_ + " && mkfs.ext4 -q -F -m 0 " + image_ +
                " && mount -o loop " + image_ + " " + dir_;
    }
    const int status = Shell(command, &out);
    INFO("as root, this test needs `" << command << "` to work (for ext4: e2fsprogs and a "
                                      << "loop device); it said: " << out);
    REQUIRE(status == 0);
    mounted_ = true;
  }
  ~SmallDisk() {
    if (mounted_) umount2(dir_.c_str(), MNT_DETACH);
    RemoveDir(dir_);
    if (!image_.empty()) std::remove(image_.c_str());
  }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_, image_;
  bool mounted_ = false;
};

// Writes a file until the disk refuses; returns the bytes written.
size_t FillUp(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  REQUIRE(f != nullptr);
  std::setvbuf(f, nullptr, _IONBF, 0);
  const std::string block(512, 'x');
  size_t written = 0;
  while (std::fwrite(block.data(), 1, block.size(), f) == block.size()) written += block.size();
  // What is left may be less than a block.
  while (std::fwrite("x", 1, 1, f) == 1) ++written;
  std::fclose(f);
  return written;
}

json X(const json& transitions) {
  json xs = json::array();
  for (const json& t : transitions) xs.push_back({t["x"], t["u"], t["x_next"], t["t"]});
  return xs;
}

json StoredX(Daemon& d, const std::string& id) {
  json all = json::array();
  while (true) {
    const Reply r = d.Get("/v1/sessions/" + id +
                          "/transitions?start=" + std::to_string(all.size()) + "&limit=10000");
    REQUIRE(r.status == 200);
    for (const json& t : r.body["transitions"])
      all.push_back({t["x"], t["u"], t["x_next"], t["t"]});
    if (r.body["transitions"].empty()) return all;
  }
}

}  // namespace

TEST_CASE("a full disk: 507 and nothing stored, reads go on, writes resume once there is room",
          "[persistence][disk]") {
  if (geteuid() != 0) {
    WARN("not root (euid " << geteuid()
                           << "): cannot mount a small file system, so the full-disk "
                              "test did not run; CI runs it as root");
    return;
  }
  const std::string kind = GENERATE("tmpfs", "ext4");
  const std::string snapshots = GENERATE("1048576", "1");  // none in this disk, or all the time
  CAPTURE(kind, snapshots);
  SmallDisk disk(kind);
  const std::string data = disk.dir() + "/data";
  const std::vector<std::string> args = {"--data-dir",       data,      "--fsync",     "always",
                                         "--snapshot-bytes", snapshots, "--log-level", "warn"};
  json config = LinearConfig();
  config["buffer"] = {{"capacity", 400}};
  config["refit"] = {{"every", 100}, {"window", 200}, {"min_samples", 50}};
  config["history_limit"] = 2;

  auto d = std::make_unique<Daemon>(args);
  const std::string a = d->CreateSession(config);
  const std::string b = d->CreateSession(config);
  REQUIRE(d->Post("/v1/sessions/" + b + "/transitions", EulerTransitions(60, 0.1, 7)).status ==
          200);
  const json b_before = d->Get("/v1/sessions/" + b).body;

  // Leave some 24 KiB: with --snapshot-bytes 1 the first snapshot (a full buffer, ~19 KB) then
  // no longer fits beside the log.
  const std::string filler = disk.dir() + "/filler", filler2 = disk.dir() + "/filler2";
  const size_t filled = FillUp(filler);
  fs::resize_file(filler, filled > 24576 ? filled - 24576 : 0);

  // Push to a until the disk is full.
  json acknowledged = json::array();
  Reply refused;
  int pushes = 0;
  for (; pushes < 400; ++pushes) {
    const json batch = EulerTransitions(40, 0.1, 100 + static_cast<unsigned>(pushes), 4.0 * pushes);
    const Reply r = d->Post("/v1/sessions/" + a + "/transitions", batch);
    if (r.status != 200) {
      refused = r;
      break;
    }
    for (const json& t : X(batch["transitions"])) acknowledged.push_back(t);
  }
  std::printf(
      "disk full (%s, --snapshot-bytes %s): %d pushes of 40 acknowledged before the "
      "first 507\n",
      kind.c_str(), snapshots.c_str(), pushes);
  REQUIRE(refused.status == 507);
  CHECK(refused.Code() == "storage_unavailable");
  CHECK_THAT(refused.Message(), Catch::StartsWith("the data directory is full (No space left on "
                                                  "device)") &&
                                    Catch::Contains("nothing of this request was stored"));
  // Whatever room is left goes to a second filler. A small record may still fit in the last
  // block of a log (what a full disk really does): such requests are acknowledged, and
  // counted as such; anything that needs a new block is refused.
  FillUp(filler2);
  json model = d->Get("/v1/sessions/" + a + "/model").body;
  const auto check_unchanged = [&](Daemon& daemon) {
    const json stored = StoredX(daemon, a);
    const size_t held = std::min<size_t>(acknowledged.size(), 400);
    CHECK(stored.size() == held);
    CHECK(stored == json(std::vector<json>(acknowledged.end() - static_cast<long>(held),
                                           acknowledged.end())));
    CHECK(daemon.Get("/v1/sessions/" + a + "/model").body == model);
  };
  for (int i = 0; i < 3; ++i) {
    const Reply r = d->Post("/v1/sessions/" + a + "/transitions", EulerTransitions(200, 0.1, 9));
    CHECK(r.status == 507);
    const Reply fit = d->Post("/v1/sessions/" + a + "/refit", json::object());
    CHECK((fit.status == 200 || fit.status == 507));
    if (fit.status == 200) model = d->Get("/v1/sessions/" + a + "/model").body;
    const json one = EulerTransitions(1, 0.1, 10 + static_cast<unsigned>(i), 9000.0 + i);
    const Reply step =
        d->Post("/v1/sessions/" + a + "/step", {{"transition", one["transitions"][0]}});
    CHECK((step.status == 200 || step.status == 507));
    if (step.status == 200) {
      acknowledged.push_back(X(one["transitions"])[0]);
      model = d->Get("/v1/sessions/" + a + "/model").body;
    }
    check_unchanged(*d);
  }
  // Reads go on, for this session and the other one.
  CHECK(d->Get("/healthz").status == 200);
  CHECK(d->Get("/v1/sessions").body["sessions"].size() == 2);
  CHECK(d->Post("/v1/sessions/" + a + "/act", {{"x", {0.1, 0.2}}}).status == 200);
  CHECK(d->Post("/v1/sessions/" + a + "/predict", {{"x", {0.1, 0.2}}, {"u", {{0.5}}}}).status ==
        200);
  CHECK(d->Get("/v1/sessions/" + a + "/model/history").status == 200);
  CHECK(d->Get("/v1/sessions/" + b).body == b_before);
  CHECK(d->Post("/v1/sessions/" + b + "/transitions", EulerTransitions(200, 0.1, 8)).status == 507);
  CHECK(d->Get("/v1/sessions/" + b).body == b_before);
  // A creation fails and leaves nothing.
  const Reply created = d->Post("/v1/sessions", config);
  CHECK(created.status == 507);
  CHECK_THAT(created.Message(), Catch::Contains("no session was created"));
  size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(data + "/sessions")) ++entries;
  CHECK(entries == 2);
  const std::string metrics = d->Get("/metrics").text;
  CHECK_THAT(metrics, Catch::Contains("sindyrld_storage_failures_total{operation=\"append\"}") &&
                          !Catch::Contains("{operation=\"append\"} 0\n") &&
                          !Catch::Contains("{operation=\"create\"} 0\n"));
  if (snapshots == "1") {
    // The first snapshot did not fit: it failed, and the log went on.
    CHECK_THAT(metrics, !Catch::Contains("{operation=\"snapshot\"} 0\n"));
  }

  // Room again: the same daemon takes writes, no restart.
  fs::remove(filler);
  fs::remove(filler2);
  const json more = EulerTransitions(40, 0.1, 5000, 9000.0);
  const Reply resumed = d->Post("/v1/sessions/" + a + "/transitions", more);
  INFO(d->log());
  REQUIRE(resumed.status == 200);
  for (const json& t : X(more["transitions"])) acknowledged.push_back(t);
  CHECK(d->Post("/v1/sessions/" + b + "/transitions", EulerTransitions(5, 0.1, 8)).status == 200);
  const std::string c = d->CreateSession(config);
  CHECK(d->Delete("/v1/sessions/" + b).status == 204);
  const json a_now = d->Get("/v1/sessions/" + a).body;
  const json model_now = d->Get("/v1/sessions/" + a + "/model").body;

  // A restart serves what was acknowledged, and nothing of what was refused.
  d->process().Stop(SIGKILL);
  d = std::make_unique<Daemon>(args);
  CHECK(d->Get("/v1/sessions").body["sessions"].size() == 2);
  CHECK(d->Get("/v1/sessions/" + b).status == 404);
  CHECK(d->Get("/v1/sessions/" + c).status == 200);
  CHECK(d->Get("/v1/sessions/" + a).body == a_now);
  CHECK(d->Get("/v1/sessions/" + a + "/model").body == model_now);
  const json stored = StoredX(*d, a);
  CHECK(stored == json(std::vector<json>(acknowledged.end() - 400, acknowledged.end())));
}
