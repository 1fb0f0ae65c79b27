// `sindyrl sessions`: its command line, and its answer when nothing listens (the listing
// through nginx is tested end to end by tests/deploy/deploy_test.py routing).

#include <catch2/catch.hpp>
#include <sstream>

#include "cli.hpp"
#include "http_client.hpp"

using namespace sindyrl;

namespace {

CliCommand Parse(std::vector<std::string> args) {
  args.insert(args.begin(), "sindyrl");
  return ParseCli(args);
}

std::string UsageMessage(std::vector<std::string> args) {
  try {
    Parse(std::move(args));
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("cli parses sessions with --server and --json", "[cli][sessions]") {
  auto cmd = Parse({"sessions", "--server", "http://127.0.0.1:8080"});
  CHECK(cmd.kind == CliCommand::Kind::kSessions);
  CHECK(cmd.sessions.server == "http://127.0.0.1:8080");
  CHECK_FALSE(cmd.sessions.json);
  cmd = Parse({"sessions", "--json", "--server", "http://proxy.local:80/"});
  CHECK(cmd.sessions.json);
  CHECK(cmd.sessions.server == "http://proxy.local:80/");
}

TEST_CASE("cli refuses sessions without a valid --server", "[cli][sessions]") {
  CHECK(UsageMessage({"sessions"}).find("--server") != std::string::npos);
  CHECK(UsageMessage({"sessions", "--server", "localhost:8080"}).find("--server") !=
        std::string::npos);
  CHECK(UsageMessage({"sessions", "--server", "http://h:1", "--seeds", "2"}) != "");
  CHECK(UsageMessage({"sesions"}).find("sessions") != std::string::npos);
}

TEST_CASE("sessions reports a server that does not answer", "[sessions]") {
  SessionsOptions options;
  options.server = "http://127.0.0.1:1";
  std::ostringstream out, err;
  CHECK_THROWS_AS(PrintSessions(options, out, err), ApiError);
}
