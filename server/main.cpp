// sindyrld: the planning daemon, and its composition root: flags → tokens → store →
// registry → sessions loaded → Api → router → handler → HttpServer. Binds in the main
// thread, serves from a listener thread, and stops cleanly (exit 0) on SIGINT or SIGTERM,
// which the main thread waits for with sigwait. Exit 2 on a usage error, 1 when it cannot
// start.

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "api/api.hpp"
#include "app/api_handler.hpp"
#include "app/request_gate.hpp"
#include "app/router.hpp"
#include "auth/auth.hpp"
#include "http/http_server.hpp"
#include "limits/budget.hpp"
#include "metrics/metrics.hpp"
#include "registry/session_registry.hpp"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"
#include "store/session_store.hpp"

namespace {

constexpr int kUsageError = 2;
constexpr int kStartFailed = 1;

struct Flags {
  sindyrl::HttpServerOptions http;
  sindyrl::RouterOptions router;
  sindyrl::RegistryOptions registry;
  sindyrl::SessionLimits limits;
  sindyrl::StoreOptions store;
  std::string fsync = "always";
  std::string log_level = "info";
  std::string port_file;
  std::string tokens_file;
  int threads = 8;
  int threads_per_tenant = 0;  // 0: half of --threads
};

// The flags of the process and its connections: address, threads, connection and event-stream
// limits, timeouts, logging, the port file. --help lists the groups in this order.
void AddServerFlags(CLI::App& app, Flags* f) {
  app.add_option("--host", f->http.host, "Address to listen on")->capture_default_str();
  app.add_option("--port", f->http.port, "TCP port (0: any free port)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--threads", f->threads,
                 "Computations (plans, fits) run at once; the others wait, tenants in turn (a "
                 "request waiting for its session, an idle or slow connection holds none)")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--max-threads-per-tenant", f->threads_per_tenant,
                 "Of those, how many one tenant may run at once (0: half of --threads, at least 1)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--max-connections", f->http.max_connections,
                 "Connections open at once, each on its own thread (more: 503 at once)")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  app.add_option("--max-connections-per-address", f->http.max_connections_per_address,
                 "Connections open at once from one client address (more: 503 at once); behind "
                 "a proxy every connection is the proxy's")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  app.add_option("--read-timeout", f->http.read_timeout,
                 "Seconds for a whole request (line, headers, body) from its first byte (then 408)")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();
  app.add_option("--keep-alive-timeout", f->http.keep_alive_timeout,
                 "Seconds an idle connection stays open between requests (less under pressure)")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();
  app.add_option("--max-event-streams", f->router.events.max_streams,
                 "Event streams (GET .../events) open at once; each holds a connection and its "
                 "thread (more: 429)")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  app.add_option("--max-event-streams-per-tenant", f->router.events.max_streams_per_tenant,
                 "Event streams open at once per tenant (more: 429)")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  app.add_option("--event-keep-alive", f->router.events.keep_alive,
                 "Seconds an event stream may stay silent before a keep-alive comment is sent")
      ->check(CLI::Range(0.05, 300.0))
      ->capture_default_str();
  app.add_option("--log-level", f->log_level, "trace, debug, info, warn, error, critical or off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--max-body-bytes", f->http.max_body_bytes,
                 "Largest request body accepted (larger: 413)")
      ->check(CLI::Range(size_t{1024}, size_t{1} << 32))
      ->capture_default_str();
  app.add_option("--port-file", f->port_file,
                 "Write the bound port and a newline to FILE once connections are accepted");
}

// The flags of sessions and tenants: ids, counts, tokens and the per-session work limits.
void AddSessionFlags(CLI::App& app, Flags* f) {
  app.add_option("--node-id", f->registry.node_id,
                 "Start every session id this daemon creates with NAME- (letters and digits, "
                 "at most 32), so a proxy can route by the prefix")
      ->check([](const std::string& name) {
        // CLI11 prints "--node-id: " and the sentence; empty: valid.
        const sindyrl::Issue issue = sindyrl::ValidateNodeId(name);
        return issue ? issue->Sentence() : std::string();
      });
  app.add_option("--max-sessions", f->registry.max_sessions,
                 "Sessions in all (more: 429 resource_exhausted)")
      ->check(CLI::Range(size_t{1}, size_t{1} << 32))
      ->capture_default_str();
  app.add_option("--max-sessions-per-tenant", f->registry.max_sessions_per_tenant,
                 "Sessions per tenant (more: 429 resource_exhausted)")
      ->check(CLI::Range(size_t{1}, size_t{1} << 32))
      ->capture_default_str();
  app.add_option("--tokens", f->tokens_file,
                 "Token file: lines of TOKEN TENANT ('#' comments); every request but /healthz "
                 "then needs Authorization: Bearer TOKEN. Without it: one anonymous tenant");
  app.add_option("--max-buffer-capacity", f->limits.max_buffer_capacity,
                 "Largest buffer.capacity (and agent.buffer_capacity) of a session (more: 429)")
      ->check(CLI::Range(int64_t{1}, sindyrl::kMaxBufferCapacity))
      ->capture_default_str();
  app.add_option("--max-plan-budget", f->limits.max_plan_budget,
                 "Largest planner.population x horizon x iterations of a session (more: 429)")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 40))
      ->capture_default_str();
  app.add_option("--max-plan-cost", f->limits.max_plan_cost,
                 "Largest rollout-kernel work of one act: the plan budget x ensemble copies x rk4 "
                 "stages x (features x states, or a network's parameters) (more: 429)")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 50))
      ->capture_default_str();
  app.add_option("--max-fit-cells", f->limits.max_fit_cells,
                 "Largest design matrix of one fit: (buffer.capacity + each ensemble member's "
                 "rows) x features (more: 429)")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 40))
      ->capture_default_str();
  app.add_option("--max-train-cost", f->limits.max_train_cost,
                 "Largest work of one training of an agent.kind dyna policy: "
                 "agent.policy.steps_per_fit x (the model step + the networks' parameters x "
                 "their passes) (more: 429)")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 50))
      ->capture_default_str();
  app.add_option("--max-history", f->limits.max_history,
                 "Largest history_limit of a session (more: 429)")
      ->check(CLI::Range(1, sindyrl::kMaxHistoryLimit))
      ->capture_default_str();
}

// The flags of --data-dir and how it is written.
void AddStoreFlags(CLI::App& app, Flags* f) {
  app.add_option("--data-dir", f->store.dir,
                 "Keep every session (configuration, transitions, models) in DIR and serve them "
                 "again after a restart. Without it: in memory only");
  app.add_option("--fsync", f->fsync,
                 "With --data-dir: always (a transition is on disk before it is acknowledged), "
                 "batch (synced every --fsync-batch-ms: a power loss may lose that much) or "
                 "never (the kernel decides)")
      ->check(CLI::IsMember({"always", "batch", "never"}))
      ->capture_default_str();
  app.add_option("--fsync-batch-ms", f->store.batch_ms, "With --data-dir: the sync period")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  app.add_option("--snapshot-bytes", f->store.snapshot_min_bytes,
                 "With --data-dir: a session's log is replaced by a snapshot once it holds this "
                 "many bytes and more than the last snapshot (0: never)")
      ->capture_default_str();
}

// Fills *f from argv; nullopt to go on, else the exit status (0 after --help and --version).
std::optional<int> ParseFlags(int argc, char** argv, Flags* f) {
  CLI::App app{
      "sindyrld: a planning service for model-based RL with sparse (SINDy) dynamics models"};
  AddServerFlags(app, f);
  AddSessionFlags(app, f);
  AddStoreFlags(app, f);
  app.set_version_flag("--version", std::string("sindyrld ") + SINDYRL_VERSION);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version end here too, with CLI11's status 0; a usage error is 2, as for
    // sindyrl and most tools (CLI11's own codes are 100 and up).
    return app.exit(e) == 0 ? 0 : kUsageError;
  }
  return std::nullopt;
}

// Writes "PORT\n" to a temporary file next to `path`, then renames it over `path`, so a
// reader polling for the file never sees it half written.
bool WritePortFile(const std::string& path, int port) {
  const std::string tmp = path + ".tmp." + std::to_string(getpid());
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return false;
    out << port << "\n";
    out.flush();
    if (!out) return false;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

// The tenants' tokens (null without --tokens); throws with a message that quotes no token.
std::shared_ptr<const sindyrl::Authenticator> LoadTokens(const Flags& f) {
  if (f.tokens_file.empty()) {
    spdlog::info("no --tokens: one anonymous tenant, requests are not authenticated");
    if (f.http.host != "127.0.0.1" && f.http.host != "localhost" && f.http.host != "::1") {
      spdlog::warn("listening on {} without --tokens: anyone who can reach it can use it",
                   f.http.host);
    }
    return nullptr;
  }
  auto auth =
      std::make_shared<const sindyrl::Authenticator>(sindyrl::Authenticator::Load(f.tokens_file));
  if (!auth->warning().empty()) spdlog::warn("{}", auth->warning());
  // Before the port file is written: whoever waits for it can read this already.
  spdlog::info("bearer tokens required: {} tokens for {} tenants from {}", auth->size(),
               auth->tenants().size(), f.tokens_file);
  return auth;
}

void LoadSessions(sindyrl::SessionStore& store, sindyrl::SessionRegistry* registry,
                  const Flags& f) {
  sindyrl::LoadReport r;
  for (sindyrl::StoredSession& s : store.LoadAll(&r)) {
    if (!registry->Insert(s.session, s.tenant)) {
      throw std::runtime_error("session " + s.session->id() + " is stored twice");
    }
  }
  spdlog::info(
      "data directory {}: {} sessions restored ({} transitions, {} models, {:.1f} MB read, "
      "{} torn tails dropped) in {:.3f} s; --fsync {}",
      f.store.dir, r.sessions, r.transitions, r.models, r.bytes / 1e6, r.torn_tails, r.seconds,
      f.fsync);
}

// Binds, writes the port file, serves until SIGINT or SIGTERM (blocked in every thread by
// main), and stops.
int Serve(sindyrl::HttpServer& server, const Flags& f, const sigset_t& stop_signals) {
  int port = 0;
  try {
    port = server.Bind();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return kStartFailed;
  }
  if (!f.port_file.empty() && !WritePortFile(f.port_file, port)) {
    spdlog::error("cannot write the port file {}", f.port_file);
    return kStartFailed;
  }
  spdlog::info("sindyrld {} listening on http://{}:{} ({} threads, {} per tenant)", SINDYRL_VERSION,
               f.http.host, port, f.threads, f.threads_per_tenant);

  std::atomic<bool> stopping{false};
  bool served = true;
  const pthread_t main_thread = pthread_self();
  std::thread listener([&] {
    served = server.Listen();
    // The accept loop ended by itself (an error): wake the main thread.
    if (!stopping) pthread_kill(main_thread, SIGTERM);
  });
  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  stopping = true;
  spdlog::info("stopping ({})", signal_number == SIGINT ? "SIGINT" : "SIGTERM");
  server.Stop();
  listener.join();
  if (!served) {
    spdlog::error("the server stopped with an error");
    return kStartFailed;
  }
  spdlog::info("stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags;
  if (const std::optional<int> status = ParseFlags(argc, argv, &flags)) return *status;

  auto logger = spdlog::stderr_color_mt("sindyrld");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(flags.log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");

  // Block the stop signals in every thread (the mask is inherited), so only sigwait sees them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  std::shared_ptr<const sindyrl::Authenticator> auth;
  try {
    auth = LoadTokens(flags);
  } catch (const std::exception& e) {
    spdlog::error("--tokens: {}", e.what());
    return kStartFailed;
  }
  std::shared_ptr<sindyrl::SessionStore> store;
  if (!flags.store.dir.empty()) {
    flags.store.fsync = *sindyrl::ParseFsyncPolicy(flags.fsync);
    try {
      store = std::make_shared<sindyrl::SessionStore>(flags.store);
    } catch (const std::exception& e) {
      spdlog::error("--data-dir: {}", e.what());
      return kStartFailed;
    }
    flags.registry.store = store;
  }
  if (flags.threads_per_tenant == 0) flags.threads_per_tenant = std::max(1, flags.threads / 2);
  flags.threads_per_tenant = std::min(flags.threads_per_tenant, flags.threads);
  flags.registry.scheduler =
      std::make_shared<sindyrl::ComputeScheduler>(flags.threads, flags.threads_per_tenant);
  sindyrl::SessionRegistry registry(flags.registry);
  if (store) {
    try {
      LoadSessions(*store, &registry, flags);
    } catch (const std::exception& e) {
      spdlog::error("--data-dir: cannot restore the sessions: {}", e.what());
      return kStartFailed;
    }
  }
  sindyrl::Metrics metrics;
  sindyrl::Api api(&registry, &metrics, flags.limits);
  sindyrl::Router router(&api, &metrics, &registry, flags.router);
  sindyrl::ApiHandler handler(&router, sindyrl::MakeRequestGate(auth, &metrics), &metrics,
                              auth != nullptr);
  sindyrl::HttpServer server(flags.http, &handler, &metrics.connections());
  return Serve(server, flags, stop_signals);
}
