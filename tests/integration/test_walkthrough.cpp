// The documentation cannot drift from the code: api/examples/walkthrough.sh runs against a
// live daemon and must print the statuses and the equations that api/examples/README.md shows.

#include <sys/wait.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cctype>
#include <cstdio>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

const std::string kExamples = std::string(SINDYRL_SOURCE_DIR) + "/api/examples";

// Runs a shell command; returns its exit status and stdout (+ stderr).
int Run(const std::string& command, std::string* output) {
  output->clear();
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  REQUIRE(pipe != nullptr);
  char buf[4096];
  size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) output->append(buf, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<std::string> Matching(const std::string& text, const std::regex& pattern) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (std::regex_search(line, pattern)) out.push_back(line);
  }
  return out;
}

const std::regex kStatusLine("^== ");
const std::regex kEquationLine(R"(^\([A-Za-z_][A-Za-z0-9_]*\)' = )");

}  // namespace

TEST_CASE("the curl walkthrough gives the answers api/examples/README.md documents",
          "[walkthrough]") {
  Daemon d;
  std::string output;
  const int status =
      Run("BASE_URL=" + d.base_url() + " bash '" + kExamples + "/walkthrough.sh'", &output);
  INFO(output);
  REQUIRE(status == 0);
  const std::string readme = ReadFile(kExamples + "/README.md");
  REQUIRE(!readme.empty());
  const auto statuses = Matching(output, kStatusLine);
  CHECK(statuses.size() >= 10);
  CHECK(statuses == Matching(readme, kStatusLine));
  const auto equations = Matching(output, kEquationLine);
  CHECK(equations.size() == 3);
  CHECK(equations == Matching(readme, kEquationLine));
}

TEST_CASE("pendulum_transitions.json is what its committed generator writes", "[walkthrough]") {
  std::string output;
  if (Run("command -v python3", &output) != 0) {
    WARN("python3 not found: generator check skipped");
    return;
  }
  REQUIRE(Run("cd '" + kExamples + "' && python3 make_pendulum_transitions.py", &output) == 0);
  CHECK(output == ReadFile(kExamples + "/pendulum_transitions.json"));
}

TEST_CASE("api/openapi.yaml documents every route and method the daemon serves", "[walkthrough]") {
  const std::string yaml = ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/openapi.yaml");
  REQUIRE(!yaml.empty());
  // path → its methods, from the two-space path keys and four-space method keys.
  std::map<std::string, std::set<std::string>> documented;
  std::string current;
  std::istringstream in(yaml);
  std::string line;
  bool in_paths = false;
  const std::regex path_key(R"(^  (/\S*):\s*$)");
  const std::regex method_key(R"(^    (get|post|put|patch|delete):\s*$)");
  std::smatch m;
  while (std::getline(in, line)) {
    if (line == "paths:") {
      in_paths = true;
    } else if (!line.empty() && line[0] != ' ') {
      in_paths = false;
    } else if (in_paths && std::regex_match(line, m, path_key)) {
      current = m[1];
      documented[current];
    } else if (in_paths && !current.empty() && std::regex_match(line, m, method_key)) {
      std::string method = m[1];
      std::transform(method.begin(), method.end(), method.begin(), ::toupper);
      documented[current].insert(method);
    }
  }
  const std::set<std::string> contract = {"/healthz",
                                          "/metrics",
                                          "/v1/version",
                                          "/v1/sessions",
                                          "/v1/sessions/{id}",
                                          "/v1/sessions/{id}/transitions",
                                          "/v1/sessions/{id}/refit",
                                          "/v1/sessions/{id}/model",
                                          "/v1/sessions/{id}/model/history",
                                          "/v1/sessions/{id}/act",
                                          "/v1/sessions/{id}/predict",
                                          "/v1/sessions/{id}/step"};
  std::set<std::string> paths;
  for (const auto& [path, methods] : documented) paths.insert(path);
  CHECK(paths == contract);

  Daemon d;
  for (const auto& [path, methods] : documented) {
    CAPTURE(path);
    const std::string concrete = std::regex_replace(path, std::regex(R"(\{id\})"), "abc");
    const Reply r = d.Send("OPTIONS", concrete);
    CHECK(r.status == 204);
    std::set<std::string> served;
    std::istringstream allow(r.Header("Allow"));
    std::string method;
    while (std::getline(allow, method, ',')) {
      method.erase(0, method.find_first_not_of(' '));
      if (method != "HEAD" && method != "OPTIONS") served.insert(method);
    }
    CHECK(served == methods);
  }
}
