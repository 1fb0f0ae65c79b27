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

#include "http_server.hpp"
#include "spdlog/sinks/stdout_color_sinks.h"
#include "spdlog/spdlog.h"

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
                 "Worker threads (each open keep-alive connection holds one)")
      ->check(CLI::Range(1, 1024))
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

  sindyrl::HttpServer server(options);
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
