// Start-up time of sindyrld --data-dir: writes SESSIONS sessions × TRANSITIONS transitions
// through the daemon's own persistence code (SessionRegistry + SessionStore, the journal the
// HTTP handlers use), then times SessionStore::LoadAll on that directory, as the daemon runs
// it before it binds. Not a Google Benchmark: one measurement of a large directory.
//
//   sindyrl_bench_startup --dir /tmp/startup --sessions 100 --transitions 100000
//       [--capacity 100000] [--batch 100] [--snapshot-bytes N (0: no snapshots)] [--load-only]
//
// The page cache is warm (the data was just written, or read by an earlier run); a cold
// start adds the disk's read time for the bytes reported.

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "codec/session_config_codec.hpp"
#include "core/random.hpp"
#include "registry/session_registry.hpp"
#include "store/session_store.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

uint64_t DiskBytes(const std::string& dir) {
  uint64_t total = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) total += e.file_size();
  }
  return total;
}

// The pendulum of the API examples: (cos θ, sin θ, ω), torque u; default sindy refits.
sindyrl::SessionConfig PendulumConfig(int64_t capacity) {
  const nlohmann::json c = {
      {"state_names", {"cos_theta", "sin_theta", "omega"}},
      {"action_names", {"u"}},
      {"dt", 0.05},
      {"action_bounds", {{"low", {-2.0}}, {"high", {2.0}}}},
      {"angles", {{{"cos", "cos_theta"}, {"sin", "sin_theta"}}}},
      {"buffer", {{"capacity", capacity}}},
      {"cost",
       {{"terms", {{{"angle", {{"cos", "cos_theta"}, {"sin", "sin_theta"}}}, {"target", M_PI}}}}}}};
  return sindyrl::ParseSessionConfig(c, sindyrl::ConfigSource::kRequest);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sindyrld start-up time on a large data directory"};
  std::string dir;
  int sessions = 100;
  int64_t transitions = 100000, capacity = 100000;
  int batch = 100;
  uint64_t snapshot_bytes = sindyrl::StoreOptions{}.snapshot_min_bytes;
  bool load_only = false;
  app.add_option("--dir", dir, "Data directory (created; must be empty unless --load-only)")
      ->required();
  app.add_option("--sessions", sessions)->capture_default_str();
  app.add_option("--transitions", transitions, "Per session")->capture_default_str();
  app.add_option("--capacity", capacity, "buffer.capacity of each session")->capture_default_str();
  app.add_option("--batch", batch, "Transitions per push")->capture_default_str();
  app.add_option("--snapshot-bytes", snapshot_bytes, "As sindyrld's flag (0: never)")
      ->capture_default_str();
  app.add_flag("--load-only", load_only, "Only time the load of an existing directory");
  CLI11_PARSE(app, argc, argv);

  sindyrl::StoreOptions options;
  options.dir = dir;
  options.fsync = sindyrl::FsyncPolicy::kNever;  // writing speed; start-up reads the same bytes
  options.snapshot_min_bytes = snapshot_bytes;

  if (!load_only) {
    if (std::filesystem::exists(dir) && !std::filesystem::is_empty(dir)) {
      std::fprintf(stderr, "%s is not empty\n", dir.c_str());
      return 1;
    }
    const auto start = Clock::now();
    auto store = std::make_shared<sindyrl::SessionStore>(options);
    sindyrl::RegistryOptions ro;
    ro.store = store;
    ro.max_sessions = static_cast<size_t>(sessions) + 1;
    ro.max_sessions_per_tenant = ro.max_sessions;
    sindyrl::SessionRegistry registry(ro);
    sindyrl::Rng rng(1);
    for (int s = 0; s < sessions; ++s) {
      auto session = registry.Create(PendulumConfig(capacity), "bench");
      double theta = rng.Uniform(-M_PI, M_PI), omega = 0.0;
      std::vector<sindyrl::Transition> b(static_cast<size_t>(batch));
      for (int64_t done = 0; done < transitions; done += batch) {
        const auto n = static_cast<size_t>(std::min<int64_t>(batch, transitions - done));
        b.resize(n);
        for (auto& tr : b) {
          const double u = rng.Uniform(-2.0, 2.0);
          tr.x = Eigen::Vector3d(std::cos(theta), std::sin(theta), omega);
          tr.u = Eigen::VectorXd::Constant(1, u);
          omega += 0.05 * (-9.81 * std::sin(theta) - 0.1 * omega + u);
          theta += 0.05 * omega;
          tr.x_next = Eigen::Vector3d(std::cos(theta), std::sin(theta), omega);
        }
        session->AddTransitions(b, {});
      }
      if ((s + 1) % 10 == 0) {
        std::fprintf(stderr, "wrote %d sessions (%.1f s)\n", s + 1, Since(start));
      }
    }
    std::printf(
        "write: %d sessions x %lld transitions (capacity %lld, batches of %d, "
        "snapshot-bytes %llu) in %.1f s\n",
        sessions, static_cast<long long>(transitions), static_cast<long long>(capacity), batch,
        static_cast<unsigned long long>(snapshot_bytes), Since(start));
  }
  std::printf("on disk: %.1f MB\n", static_cast<double>(DiskBytes(dir)) / 1e6);

  auto store = std::make_shared<sindyrl::SessionStore>(options);
  sindyrl::RegistryOptions ro;
  ro.store = store;
  sindyrl::SessionRegistry registry(ro);
  sindyrl::LoadReport r;
  for (sindyrl::StoredSession& s : store->LoadAll(&r)) registry.Insert(s.session, s.tenant);
  std::printf(
      "start-up: %zu sessions, %lld transitions held, %lld models, %.1f MB read, in %.2f s\n",
      r.sessions, static_cast<long long>(r.transitions), static_cast<long long>(r.models),
      static_cast<double>(r.bytes) / 1e6, r.seconds);
  return 0;
}
