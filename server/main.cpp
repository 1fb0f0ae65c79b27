// sindyrld: the planning daemon. Binds in the main thread, serves from a listener thread, and
// stops cleanly (exit 0) on SIGINT or SIGTERM, which the main thread waits for with sigwait.

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>

#include "auth/auth.hpp"
#include "http/http_server.hpp"
#include "limits/budget.hpp"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"
#include "store/session_store.hpp"

namespace {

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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "sindyrld: a planning service for model-based RL with sparse (SINDy) dynamics models"};
  sindyrl::HttpServerOptions options;
  std::string log_level = "info";
  std::string port_file;
  app.add_option("--host", options.host, "Address to listen on")->capture_default_str();
  app.add_option("--port", options.port, "TCP port (0: any free port)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--threads", options.threads,
                 "Requests handled at once (others wait; an idle or slow connection holds none)")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--max-connections", options.max_connections,
                 "Connections open at once, each on its own thread (more: 503 at once)")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  app.add_option("--read-timeout", options.read_timeout_seconds,
                 "Seconds for a whole request (line, headers, body) from its first byte (then 408)")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();
  app.add_option("--keep-alive-timeout", options.keep_alive_timeout_seconds,
                 "Seconds an idle connection stays open between requests (less under pressure)")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, critical or off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--max-body-bytes", options.max_body_bytes,
                 "Largest request body accepted (larger: 413)")
      ->check(CLI::Range(size_t{1024}, size_t{1} << 32))
      ->capture_default_str();
  app.add_option("--port-file", port_file,
                 "Write the bound port and a newline to FILE once connections are accepted");
  app.add_option("--node-id", options.registry.node_id,
                 "Start every session id this daemon creates with NAME- (letters and digits, "
                 "at most 32), so a proxy can route by the prefix")
      ->check([](const std::string& name) { return sindyrl::ValidateNodeId(name); });
  app.add_option("--max-sessions", options.registry.max_sessions,
                 "Sessions in all (more: 429 resource_exhausted)")
      ->check(CLI::Range(size_t{1}, size_t{1} << 32))
      ->capture_default_str();
  app.add_option("--max-sessions-per-tenant", options.registry.max_sessions_per_tenant,
                 "Sessions per tenant (more: 429 resource_exhausted)")
      ->check(CLI::Range(size_t{1}, size_t{1} << 32))
      ->capture_default_str();
  std::string tokens_file;
  app.add_option("--tokens", tokens_file,
                 "Token file: lines of TOKEN TENANT ('#' comments); every request but /healthz "
                 "then needs Authorization: Bearer TOKEN. Without it: one anonymous tenant");
  app.add_option("--max-buffer-capacity", options.limits.max_buffer_capacity,
                 "Largest buffer.capacity (and agent.buffer_capacity) of a session (more: 429)")
      ->check(CLI::Range(int64_t{1}, sindyrl::kMaxBufferCapacity))
      ->capture_default_str();
  app.add_option("--max-plan-budget", options.limits.max_plan_budget,
                 "Largest planner.population x horizon x iterations of a session (more: 429)")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 40))
      ->capture_default_str();
  app.add_option("--max-history", options.limits.max_history,
                 "Largest history_limit of a session (more: 429)")
      ->check(CLI::Range(1, sindyrl::kMaxHistoryLimit))
      ->capture_default_str();
  sindyrl::StoreOptions store_options;
  std::string fsync = "always";
  app.add_option("--data-dir", store_options.dir,
                 "Keep every session (configuration, transitions, models) in DIR and serve them "
                 "again after a restart. Without it: in memory only");
  app.add_option("--fsync", fsync,
                 "With --data-dir: always (a transition is on disk before it is acknowledged), "
                 "batch (synced every --fsync-batch-ms: a power loss may lose that much) or "
                 "never (the kernel decides)")
      ->check(CLI::IsMember({"always", "batch", "never"}))
      ->capture_default_str();
  app.add_option("--fsync-batch-ms", store_options.batch_ms, "With --fsync batch: the sync period")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  app.add_option("--snapshot-bytes", store_options.snapshot_min_bytes,
                 "With --data-dir: a session's log is replaced by a snapshot once it holds this "
                 "many bytes and more than the last snapshot (0: never)")
      ->capture_default_str();
  app.set_version_flag("--version", std::string("sindyrld ") + SINDYRL_VERSION);
  CLI11_PARSE(app, argc, argv);

  auto logger = spdlog::stderr_color_mt("sindyrld");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");

  // Block the stop signals in every thread (the mask is inherited), so only sigwait sees them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  if (!tokens_file.empty()) {
    try {
      options.auth =
          std::make_shared<const sindyrl::Authenticator>(sindyrl::Authenticator::Load(tokens_file));
    } catch (const std::exception& e) {
      spdlog::error("--tokens: {}", e.what());  // messages never quote a token
      return 1;
    }
    if (!options.auth->warning().empty()) spdlog::warn("{}", options.auth->warning());
  }
  // Before the port file is written: whoever waits for it can read this already.
  if (options.auth) {
    spdlog::info("bearer tokens required: {} tokens for {} tenants from {}", options.auth->size(),
                 options.auth->tenants().size(), tokens_file);
  } else {
    spdlog::info("no --tokens: one anonymous tenant, requests are not authenticated");
    if (options.host != "127.0.0.1" && options.host != "localhost" && options.host != "::1") {
      spdlog::warn("listening on {} without --tokens: anyone who can reach it can use it",
                   options.host);
    }
  }

  std::shared_ptr<sindyrl::SessionStore> store;
  if (!store_options.dir.empty()) {
    store_options.fsync = *sindyrl::ParseFsyncPolicy(fsync);
    try {
      store = std::make_shared<sindyrl::SessionStore>(store_options);
    } catch (const std::exception& e) {
      spdlog::error("--data-dir: {}", e.what());
      return 1;
    }
    options.registry.store = store;
  }
  sindyrl::HttpServer server(options);
  if (store) {
    try {
      sindyrl::LoadReport r;
      for (sindyrl::StoredSession& s : store->LoadAll(&r)) {
        if (!server.registry().Insert(s.session, s.tenant)) {
          throw std::runtime_error("session " + s.session->id() + " is stored twice");
        }
      }
      spdlog::info(
          "data directory {}: {} sessions restored ({} transitions, {} models, {:.1f} MB read, "
          "{} torn tails dropped) in {:.3f} s; --fsync {}",
          store_options.dir, r.sessions, r.transitions, r.models, r.bytes / 1e6, r.torn_tails,
          r.seconds, fsync);
    } catch (const std::exception& e) {
      spdlog::error("--data-dir: cannot restore the sessions: {}", e.what());
      return 1;
    }
  }
  int port = 0;
  try {
    port = server.Bind();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  if (!port_file.empty() && !WritePortFile(port_file, port)) {
    spdlog::error("cannot write the port file {}", port_file);
    return 1;
  }
  spdlog::info("sindyrld {} listening on http://{}:{} ({} threads)", SINDYRL_VERSION, options.host,
               port, options.threads);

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
    return 1;
  }
  spdlog::info("stopped");
  return 0;
}
