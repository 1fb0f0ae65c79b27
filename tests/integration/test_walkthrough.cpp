// The documentation cannot drift from the code: the commands of api/examples/README.md and of
// the README's "Using the daemon", pasted in order from the repository root, print what the
// pages show; api/examples/walkthrough.sh runs the same steps; the OpenAPI file lists every
// route the daemon serves.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

namespace fs = std::filesystem;

const std::string kSource = SINDYRL_SOURCE_DIR;
const std::string kExamples = kSource + "/api/examples";

// Runs a shell command; returns its exit status and stdout (+ stderr unless `stdout_only`).
int Run(const std::string& command, std::string* output, bool stdout_only = false) {
  output->clear();
  FILE* pipe = popen((command + (stdout_only ? "" : " 2>&1")).c_str(), "r");
  REQUIRE(pipe != nullptr);
  char buf[4096];
  size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) output->append(buf, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) out.push_back(line);
  return out;
}

std::vector<std::string> Matching(const std::string& text, const std::regex& pattern) {
  std::vector<std::string> out;
  for (const std::string& line : Lines(text)) {
    if (std::regex_search(line, pattern)) out.push_back(line);
  }
  return out;
}

const std::regex kEquationLine(R"(^\([A-Za-z_][A-Za-z0-9_]*\)' = )");

// A ```bash block of a Markdown page, the heading it is under, and the plain ``` block right
// after it (what the page says it prints), if any.
struct Block {
  std::string heading;
  std::vector<std::string> code;
  std::vector<std::string> shown;
  bool has_shown = false;
};

std::vector<Block> BashBlocks(const std::string& page) {
  std::vector<Block> blocks;
  std::string heading;
  const std::vector<std::string> lines = Lines(page);
  for (size_t i = 0; i < lines.size(); ++i) {
    if (std::regex_search(lines[i], std::regex("^#{1,4} "))) heading = lines[i];
    if (lines[i].rfind("```", 0) != 0) continue;
    if (lines[i] != "```bash") {  // another fence: skip it whole
      for (++i; i < lines.size() && lines[i] != "```"; ++i) {
      }
      continue;
    }
    Block b;
    b.heading = heading;
    for (++i; i < lines.size() && lines[i] != "```"; ++i) b.code.push_back(lines[i]);
    if (i + 1 < lines.size() && lines[i + 1] == "```") {
      b.has_shown = true;
      for (i += 2; i < lines.size() && lines[i] != "```"; ++i) b.shown.push_back(lines[i]);
    }
    blocks.push_back(b);
  }
  return blocks;
}

std::string Fmt6(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// A line as compared: a session id is {id}; in JSON, what differs from run to run or build to
// build (an id, a time, a planned action and its cost) is "*" and numbers keep 6 digits.
std::string Normalized(std::string line) {
  // Not inside a number: 16 decimal digits of a double's fraction are hex digits too.
  line =
      std::regex_replace(line, std::regex("(^|[^0-9a-f.])[0-9a-f]{16}(?=[^0-9a-f]|$)"), "$1{id}");
  json j = json::parse(line, nullptr, false);
  if (j.is_discarded() || !(j.is_object() || j.is_array())) return line;
  std::function<void(json&)> walk = [&](json& v) {
    if (v.is_object()) {
      for (auto& [key, value] : v.items()) {
        if (key == "u" || key == "expected_cost" || key == "created_at" || key == "seconds") {
          value = "*";
        } else {
          walk(value);
        }
      }
    } else if (v.is_array()) {
      for (json& e : v) walk(e);
    } else if (v.is_number_float()) {
      v = std::stod(Fmt6(v.get<double>()));
    }
  };
  walk(j);
  return j.dump();
}

// Free loopback ports for the pages' 8080 and 8081 (the pages' own would clash with other
// tests and with anything else on the machine).
int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  REQUIRE(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0);
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

// A directory that looks like the repository root to the pages' commands: api/ and
// build/server/sindyrld as the test was built with them (a file a command writes in the
// current directory lands there, not in the source tree; the tokens file goes to mktemp's).
struct FakeRoot {
  std::string path = MakeTempDir();
  FakeRoot() {
    fs::create_symlink(kSource + "/api", path + "/api");
    fs::create_directories(path + "/build/server");
    fs::create_symlink(SINDYRLD_PATH, path + "/build/server/sindyrld");
  }
  ~FakeRoot() { RemoveDir(path); }
};

// The pages' commands as one bash script, pasted in order: the build step left out (this is a
// built tree), ports 8080 and 8081 moved, and after a daemon started in the background a wait
// for its /healthz (a person pasting line by line waits without noticing). Each block's
// output follows a line "@@ N".
std::string PasteInOrder(const std::vector<Block>& blocks, int port_a, int port_b) {
  std::string script = "set -euo pipefail\n";
  for (size_t i = 0; i < blocks.size(); ++i) {
    script += "echo '@@ " + std::to_string(i) + "'\n";
    for (std::string line : blocks[i].code) {
      if (line.rfind("./scripts/build.sh", 0) == 0) continue;
      line = std::regex_replace(line, std::regex("8080"), std::to_string(port_a));
      line = std::regex_replace(line, std::regex("8081"), std::to_string(port_b));
      script += line + "\n";
      std::smatch m;
      if (std::regex_search(line, m, std::regex(R"(^build/server/sindyrld .*--port (\d+).*&)"))) {
        script += "for _ in $(seq 200); do curl -sf localhost:" + m[1].str() +
                  "/healthz >/dev/null && break; sleep 0.05; done\n";
      }
    }
  }
  return script + "kill $(jobs -p) 2>/dev/null || true\nwait 2>/dev/null || true\n";
}

// What the script printed, by block.
std::map<size_t, std::vector<std::string>> ByBlock(const std::string& output) {
  std::map<size_t, std::vector<std::string>> out;
  size_t current = 0;
  for (const std::string& line : Lines(output)) {
    if (line.rfind("@@ ", 0) == 0) {
      current = std::stoul(line.substr(3));
      out[current];
    } else {
      out[current].push_back(line);
    }
  }
  return out;
}

std::vector<std::string> NormalizedAll(const std::vector<std::string>& lines) {
  std::vector<std::string> out;
  for (const std::string& l : lines) out.push_back(Normalized(l));
  return out;
}

std::string RunScript(const FakeRoot& root, const std::string& script, int* status) {
  const std::string file = root.path + "/paste.sh";
  std::ofstream(file) << script;
  std::string output;
  // A command that never returns (a daemon started in the foreground) fails, not hangs.
  *status = Run("cd '" + root.path + "' && timeout 120 bash paste.sh", &output, true);
  return output;
}

}  // namespace

TEST_CASE("api/examples/README.md pasted in order from the root prints what the page shows",
          "[walkthrough]") {
  const std::string page = ReadFile(kExamples + "/README.md");
  const std::vector<Block> blocks = BashBlocks(page);
  REQUIRE(blocks.size() >= 12);  // the daemon, ten steps, the stop
  FakeRoot root;
  int status = 0;
  const std::string output = RunScript(root, PasteInOrder(blocks, FreePort(), FreePort()), &status);
  INFO(output);
  REQUIRE(status == 0);
  const auto printed = ByBlock(output);
  int compared = 0;
  for (size_t i = 0; i < blocks.size(); ++i) {
    CAPTURE(blocks[i].heading);
    const std::vector<std::string> got =
        printed.count(i) ? printed.at(i) : std::vector<std::string>{};
    if (!blocks[i].has_shown) {
      CHECK(got.empty());
      continue;
    }
    CHECK(NormalizedAll(got) == NormalizedAll(blocks[i].shown));
    ++compared;
  }
  CHECK(compared == 10);
  CHECK(Matching(output, kEquationLine).size() == 3);
}

TEST_CASE("api/examples/walkthrough.sh runs the page's steps and prints what it shows",
          "[walkthrough]") {
  Daemon d;
  std::string output;
  const int status =
      Run("BASE_URL=" + d.base_url() + " bash '" + kExamples + "/walkthrough.sh'", &output);
  INFO(output);
  REQUIRE(status == 0);
  // "== N. TITLE" and the lines after it: the step's output.
  std::map<std::string, std::vector<std::string>> steps;
  std::string current;
  for (const std::string& line : Lines(output)) {
    if (line.rfind("== ", 0) == 0) {
      current = "## " + line.substr(3);
      steps[current];
    } else {
      steps[current].push_back(line);
    }
  }
  int compared = 0;
  for (const Block& b : BashBlocks(ReadFile(kExamples + "/README.md"))) {
    if (!std::regex_search(b.heading, std::regex(R"(^## \d+\.)"))) continue;
    CAPTURE(b.heading);
    REQUIRE(steps.count(b.heading) == 1);
    CHECK(NormalizedAll(steps[b.heading]) == NormalizedAll(b.shown));
    ++compared;
  }
  CHECK(compared == 10);
}

TEST_CASE("the README's daemon commands work pasted in order from the root", "[walkthrough]") {
  // Its "Using the daemon" section: a daemon, the curl lines, code export, a second daemon with
  // tokens. A comment-only line shows what the command above it prints.
  const std::string readme = ReadFile(kSource + "/README.md");
  const size_t from = readme.find("## Using the daemon");
  REQUIRE(from != std::string::npos);
  const std::string section = readme.substr(from, readme.find("\n## ", from + 1) - from);
  const std::vector<Block> blocks = BashBlocks(section);
  REQUIRE(blocks.size() == 4);
  FakeRoot root;
  int status = 0;
  const std::string output = RunScript(root, PasteInOrder(blocks, FreePort(), FreePort()), &status);
  INFO(output);
  REQUIRE(status == 0);
  const auto printed = ByBlock(output);
  for (size_t i = 0; i < blocks.size(); ++i) {
    std::vector<std::string> shown;
    for (const std::string& line : blocks[i].code) {
      if (line.rfind("# ", 0) == 0) shown.push_back(line.substr(2));
    }
    CAPTURE(i);
    const std::vector<std::string> got =
        printed.count(i) ? printed.at(i) : std::vector<std::string>{};
    CHECK(NormalizedAll(got) == NormalizedAll(shown));
  }
  CHECK(Matching(output, kEquationLine).size() == 3);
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
                                          "/v1/sessions/{id}/model/code",
                                          "/v1/sessions/{id}/model/history",
                                          "/v1/sessions/{id}/policy",
                                          "/v1/sessions/{id}/act",
                                          "/v1/sessions/{id}/predict",
                                          "/v1/sessions/{id}/linearize",
                                          "/v1/sessions/{id}/lqr",
                                          "/v1/sessions/{id}/step",
                                          "/v1/sessions/{id}/events",
                                          "/ui",
                                          "/ui/sessions/{id}",
                                          "/ui/assets/{name}"};
  std::set<std::string> paths;
  for (const auto& [path, methods] : documented) paths.insert(path);
  CHECK(paths == contract);

  Daemon d;
  for (const auto& [path, methods] : documented) {
    CAPTURE(path);
    const std::string concrete = std::regex_replace(path, std::regex(R"(\{[a-z]+\})"), "abc");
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

TEST_CASE("api/openapi.yaml lists 507 on every request that writes, and only there, 400 on all",
          "[walkthrough]") {
  const std::string yaml = ReadFile(kSource + "/api/openapi.yaml");
  // "METHOD path" → the statuses its responses list.
  std::map<std::string, std::set<int>> statuses;
  std::string path, operation;
  bool in_paths = false;
  const std::regex path_key(R"(^  (/\S*):\s*$)");
  const std::regex method_key(R"(^    (get|post|delete):\s*$)");
  const std::regex status_key(R"re(^        "(\d{3})":)re");
  std::smatch m;
  for (const std::string& line : Lines(yaml)) {
    if (line == "paths:") {
      in_paths = true;
    } else if (!line.empty() && line[0] != ' ') {
      in_paths = false;
    } else if (in_paths && std::regex_match(line, m, path_key)) {
      path = m[1];
    } else if (in_paths && std::regex_match(line, m, method_key)) {
      std::string method = m[1];
      std::transform(method.begin(), method.end(), method.begin(), ::toupper);
      operation = method + " " + path;
      statuses[operation];
    } else if (in_paths && std::regex_search(line, m, status_key)) {
      statuses[operation].insert(std::stoi(m[1]));
    }
  }
  const std::set<std::string> writes = {
      "POST /v1/sessions", "DELETE /v1/sessions/{id}", "POST /v1/sessions/{id}/transitions",
      "POST /v1/sessions/{id}/refit", "POST /v1/sessions/{id}/step"};
  REQUIRE(statuses.size() >= 13);
  for (const auto& [op, codes] : statuses) {
    CAPTURE(op);
    CHECK(codes.count(507) == writes.count(op));
    CHECK(codes.count(400) == 1);  // every route refuses a query parameter it does not take
  }
  CHECK(yaml.find("storage_unavailable 507") != std::string::npos);
}

TEST_CASE("api/openapi.yaml's session id pattern matches the ids the daemon makes",
          "[walkthrough]") {
  // The SessionId parameter's and Session.id's patterns: the ones that end in 16 hex digits.
  const std::string yaml = ReadFile(kSource + "/api/openapi.yaml");
  std::vector<std::string> patterns;
  const std::regex id_pattern(R"re(pattern: "(\^[^"]*\{16\}\$)")re");
  std::smatch m;
  for (const std::string& line : Lines(yaml)) {
    if (std::regex_search(line, m, id_pattern)) patterns.push_back(m[1]);
  }
  REQUIRE(patterns.size() == 2);
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{}, std::vector<std::string>{"--node-id", "node1"},
        std::vector<std::string>{"--node-id", "Rack7B"}}) {
    Daemon d(args);
    const std::string id = d.CreateSession(LinearConfig());
    CAPTURE(id);
    for (const std::string& pattern : patterns) {
      CAPTURE(pattern);
      CHECK(std::regex_match(id, std::regex(pattern)));
    }
  }
}
