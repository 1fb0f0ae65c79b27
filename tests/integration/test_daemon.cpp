// The daemon as a process: start-up, the port file, --help/--version, the access log,
// signals, and binding.

#include <catch2/catch.hpp>
#include <chrono>
#include <regex>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The version the build was configured with, from the project's CMakeLists.txt.
std::string ProjectVersion() {
  const std::string text = ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/CMakeLists.txt");
  std::smatch m;
  REQUIRE(std::regex_search(text, m, std::regex(R"(project\(sindyrl VERSION ([0-9.]+))")));
  return m[1];
}

}  // namespace

TEST_CASE("healthz and version answer JSON", "[daemon]") {
  Daemon d;
  Reply r = d.Get("/healthz");
  CHECK(r.status == 200);
  CHECK(r.body == json{{"status", "ok"}});
  CHECK(r.Header("Content-Type") == "application/json");
  r = d.Get("/v1/version");
  REQUIRE(r.status == 200);
  CHECK(r.body["name"] == "sindyrld");
  CHECK(r.body["api"] == "v1");
  CHECK(r.body["version"] == ProjectVersion());
  CHECK(d.log().find("listening on http://127.0.0.1:" + std::to_string(d.port())) !=
        std::string::npos);
}

TEST_CASE("SIGTERM and SIGINT stop the daemon cleanly with exit 0", "[daemon]") {
  const int sig = GENERATE(SIGTERM, SIGINT);
  CAPTURE(sig);
  Daemon d;
  // An open keep-alive connection must not hold the shutdown up for long.
  REQUIRE(d.Get("/healthz").status == 200);
  const auto start = std::chrono::steady_clock::now();
  CHECK(d.process().Stop(sig, 10.0) == 0);
  CHECK(Seconds(start) < 3.0);
  CHECK(d.log().find("stopped") != std::string::npos);
}

TEST_CASE("a second daemon on the same port fails to bind (no SO_REUSEPORT)", "[daemon]") {
  Daemon first;
  std::string output;
  const int status =
      RunDaemonToExit({"--host", "127.0.0.1", "--port", std::to_string(first.port())}, &output);
  CHECK(status == 1);
  CHECK(output.find("cannot bind 127.0.0.1:" + std::to_string(first.port())) != std::string::npos);
  CHECK(first.Get("/healthz").status == 200);
}

TEST_CASE("the help and version flags and bad options exit as they should", "[daemon]") {
  std::string output;
  CHECK(RunDaemonToExit({"--help"}, &output) == 0);
  for (const char* option :
       {"--host", "--port", "--threads", "--log-level", "--max-body-bytes", "--port-file",
        "--version", "--max-connections", "--max-connections-per-address"}) {
    CHECK(output.find(option) != std::string::npos);
  }
  CHECK(RunDaemonToExit({"--version"}, &output) == 0);
  CHECK(output == std::string("sindyrld ") + ProjectVersion() + "\n");
  // Usage errors exit 2, as sindyrl's do (CLI11's own statuses are 105, 109, ...).
  CHECK(RunDaemonToExit({"--threads", "0"}, &output) == 2);
  CHECK(output.find("--threads") != std::string::npos);
  CHECK(RunDaemonToExit({"--log-level", "loud"}, &output) == 2);
  CHECK(RunDaemonToExit({"--port", "70000"}, &output) == 2);
  CHECK(RunDaemonToExit({"--no-such-flag"}, &output) == 2);
  CHECK(RunDaemonToExit({"--max-connections-per-address", "0"}, &output) == 2);
}

TEST_CASE("one access-log line per request with method and path and status and microseconds",
          "[daemon]") {
  Daemon d;
  REQUIRE(d.Get("/healthz").status == 200);
  REQUIRE(d.Get("/no/such/route").status == 404);
  REQUIRE(d.Post("/v1/sessions", json::object()).status == 400);
  REQUIRE(d.process().Stop(SIGTERM) == 0);
  const std::string log = d.log();
  INFO(log);
  CHECK(std::regex_search(log, std::regex("\"GET /healthz\" 200 [0-9]+us")));
  CHECK(std::regex_search(log, std::regex("\"GET /no/such/route\" 404 [0-9]+us")));
  CHECK(std::regex_search(log, std::regex("\"POST /v1/sessions\" 400 [0-9]+us")));
}
