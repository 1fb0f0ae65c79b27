// HTTP/1.1 conformance of the daemon on a raw socket: RFC 9112 message framing, the request
// smuggling shapes of issue 13, and pipelining. The cases are data
// (http_conformance_cases.json), shared with tests/deploy/deploy_test.py, which sends the
// same bytes through nginx. Each case gets a connection of its own; the answers on it are
// counted and checked in order, the connection must be closed (or usable) as the case says,
// and nothing hidden may run (the daemon's session count moves only as the case says).

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The JSON strings hold bytes as code points U+0000..U+00FF (nlohmann gives UTF-8).
std::string Latin1(const std::string& utf8) {
  std::string out;
  for (size_t i = 0; i < utf8.size(); ++i) {
    const auto c = static_cast<unsigned char>(utf8[i]);
    if (c < 0x80) {
      out.push_back(static_cast<char>(c));
    } else {
      REQUIRE((c & 0xe0) == 0xc0);  // two-byte sequences only: code points up to U+07FF
      REQUIRE(i + 1 < utf8.size());
      const unsigned cp = ((c & 0x1fu) << 6) | (static_cast<unsigned char>(utf8[++i]) & 0x3fu);
      REQUIRE(cp <= 0xff);
      out.push_back(static_cast<char>(cp));
    }
  }
  return out;
}

struct Case {
  std::string name;
  std::string bytes;
  std::vector<int> expect;
  bool close = true;
  std::string code, message;
  int creates = 0;
};

std::vector<Case> LoadCases() {
  const json doc = json::parse(
      ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/tests/integration/http_conformance_cases.json"));
  std::map<std::string, std::string> parts;
  for (const auto& [k, v] : doc["parts"].items()) parts[k] = Latin1(v.get<std::string>());
  const std::regex part(R"(\{(?:(len|len_hex):|repeat:([0-9]+):)?([a-z_]+)\})");
  std::function<std::string(const std::string&, int)> expand = [&](const std::string& text,
                                                                   int depth) {
    REQUIRE(depth < 8);
    std::string out;
    auto begin = std::sregex_iterator(text.begin(), text.end(), part);
    size_t last = 0;
    for (auto it = begin; it != std::sregex_iterator(); ++it) {
      const std::smatch& m = *it;
      out += text.substr(last, static_cast<size_t>(m.position()) - last);
      last = static_cast<size_t>(m.position() + m.length());
      const auto found = parts.find(m[3]);
      if (found == parts.end()) {
        out += m.str();
        continue;
      }
      const std::string value = expand(found->second, depth + 1);
      if (m[1] == "len") {
        out += std::to_string(value.size());
      } else if (m[1] == "len_hex") {
        char hex[32];
        std::snprintf(hex, sizeof hex, "%zx", value.size());
        out += hex;
      } else if (m[2].matched) {
        for (int i = 0; i < std::stoi(m[2]); ++i) out += value;
      } else {
        out += value;
      }
    }
    return out + text.substr(last);
  };
  std::vector<Case> cases;
  for (const json& c : doc["cases"]) {
    Case k;
    k.name = c["name"];
    k.bytes = expand(Latin1(c["send"]), 0);
    k.expect = c["expect"].get<std::vector<int>>();
    k.close = c.value("close", true);
    k.code = c.value("code", "");
    k.message = c.value("message", "");
    k.creates = c.value("creates", 0);
    cases.push_back(std::move(k));
  }
  return cases;
}

struct Answer {
  int status = 0;
  std::string head;
  std::string body;
};

// The whole answers at the start of `bytes` (bodies by Content-Length; 1xx and 204 have
// none); *rest gets what follows them.
std::vector<Answer> ParseAnswers(const std::string& bytes, std::string* rest) {
  std::vector<Answer> out;
  size_t pos = 0;
  while (true) {
    const size_t end = bytes.find("\r\n\r\n", pos);
    if (end == std::string::npos) break;
    Answer a;
    a.head = bytes.substr(pos, end - pos);
    std::smatch m;
    if (!std::regex_search(a.head, m, std::regex("^HTTP/1\\.1 ([0-9]{3}) "))) break;
    a.status = std::stoi(m[1]);
    size_t length = 0;
    if (std::regex_search(a.head, m, std::regex("\r\nContent-Length: ([0-9]+)"))) {
      length = std::stoul(m[1]);
    } else if (a.status >= 200 && a.status != 204) {
      break;  // the daemon always sends a length
    }
    if (bytes.size() < end + 4 + length) break;
    a.body = bytes.substr(end + 4, length);
    out.push_back(a);
    pos = end + 4 + length;
  }
  *rest = bytes.substr(pos);
  return out;
}

struct Exchange {
  std::vector<Answer> answers;
  std::string rest;
  bool closed = false;
  int fd = -1;
};

// Sends `bytes` (at once, or in pieces of `piece` bytes with a pause between them) and reads
// until the daemon closes, or until `want` answers are in and nothing came for 0.3 s.
Exchange Run(int port, const std::string& bytes, size_t want, size_t piece = 0) {
  Exchange e;
  e.fd = ConnectLoopback(port);
  const int yes = 1;
  setsockopt(e.fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  const size_t step = piece == 0 ? bytes.size() : piece;
  for (size_t sent = 0; sent < bytes.size(); sent += step) {
    const size_t n = std::min(step, bytes.size() - sent);
    if (send(e.fd, bytes.data() + sent, n, MSG_NOSIGNAL) != static_cast<ssize_t>(n)) break;
    if (piece) std::this_thread::sleep_for(std::chrono::microseconds(300));
  }
  std::string got;
  const auto start = Clock::now();
  auto last = Clock::now();
  char buf[65536];
  while (Since(start) < 5.0) {
    pollfd p{e.fd, POLLIN, 0};
    if (poll(&p, 1, 20) <= 0) {
      std::string rest;
      if (ParseAnswers(got, &rest).size() >= want && Since(last) > 0.3) break;
      continue;
    }
    const ssize_t n = recv(e.fd, buf, sizeof buf, 0);
    if (n <= 0) {
      e.closed = true;
      break;
    }
    got.append(buf, static_cast<size_t>(n));
    last = Clock::now();
  }
  e.answers = ParseAnswers(got, &e.rest);
  return e;
}

size_t SessionCount(Daemon& d) {
  const Reply r = d.Get("/v1/sessions");
  REQUIRE(r.status == 200);
  return r.body["sessions"].size();
}

void CheckCase(Daemon& d, const Case& c, size_t piece) {
  CAPTURE(c.name, piece);
  const size_t before = SessionCount(d);
  Exchange e = Run(d.port(), c.bytes, c.expect.size(), piece);
  std::vector<int> statuses;
  for (const Answer& a : e.answers) statuses.push_back(a.status);
  std::string shown;
  for (const Answer& a : e.answers) shown += a.head + "\n\n" + a.body + "\n";
  INFO(shown << "rest: " << e.rest);
  CHECK(statuses == c.expect);
  CHECK(e.rest.empty());
  CHECK(e.closed == c.close);
  for (const Answer& a : e.answers) {
    if (a.status >= 400) {
      // The contract's error body, and the connection announced as closing.
      const json body = json::parse(a.body, nullptr, false);
      CHECK(body.is_object());
      CHECK(body.size() == 1);
      if (!c.code.empty()) CHECK(body["error"]["code"] == c.code);
      if (!c.message.empty()) {
        CHECK(body["error"]["message"].get<std::string>().find(c.message) != std::string::npos);
      }
      break;
    }
  }
  if (c.close && !e.answers.empty()) {
    CHECK(e.answers.back().head.find("\r\nConnection: close") != std::string::npos);
  }
  if (!e.closed) {
    // Still in step: one more request gets exactly one answer.
    const std::string more = "GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
    REQUIRE(send(e.fd, more.data(), more.size(), MSG_NOSIGNAL) ==
            static_cast<ssize_t>(more.size()));
    std::string rest;
    const std::vector<Answer> after = ParseAnswers(ReadUntilClosed(e.fd, 3.0), &rest);
    CHECK(after.size() == 1);
    CHECK((!after.empty() && after[0].status == 200));
    CHECK(rest.empty());
  }
  close(e.fd);
  CHECK(SessionCount(d) == before + static_cast<size_t>(c.creates));
}

}  // namespace

TEST_CASE("raw HTTP cases: each connection gets exactly its answers and nothing hidden runs",
          "[http][conformance]") {
  Daemon d;
  const std::vector<Case> cases = LoadCases();
  REQUIRE(cases.size() >= 30);
  int framing_errors = 0;
  for (const Case& c : cases) {
    CheckCase(d, c, 0);
    if (c.code == "bad_request") ++framing_errors;
  }
  // Each framing error closed its connection (and is counted as such).
  const std::string metrics = d.Get("/metrics").text;
  INFO(metrics);
  CHECK(metrics.find("sindyrld_connections_closed_total{reason=\"bad_request\"} " +
                     std::to_string(framing_errors) + "\n") != std::string::npos);
}

TEST_CASE("raw HTTP cases sent a few bytes at a time get the same answers", "[http][conformance]") {
  Daemon d;
  for (const Case& c : LoadCases()) {
    if (c.bytes.size() > 2000) continue;  // the long ones: the parser's unit tests split them
    CheckCase(d, c, 7);
  }
}

TEST_CASE("issue 13's reproduction: the hidden session is not created and the connection closes",
          "[http][conformance]") {
  Daemon d;
  const std::string cfg =
      ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_session.json");
  REQUIRE(!cfg.empty());
  const std::string inner =
      "POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Length: " + std::to_string(cfg.size()) +
      "\r\n\r\n" + cfg;
  const auto start = Clock::now();
  const std::string answer = RawExchange(
      d.port(),
      "BREW /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Length: " + std::to_string(inner.size()) +
          "\r\n\r\n" + inner,
      2.0);
  INFO(answer);
  // One answer, then the close (well before the client's 2 s wait).
  CHECK(answer.rfind("HTTP/1.1 400 Bad Request\r\n", 0) == 0);
  CHECK(answer.find("HTTP/1.1", 1) == std::string::npos);
  CHECK(Since(start) < 1.5);
  CHECK(answer.find("\"bad_request\"") != std::string::npos);
  CHECK(d.Get("/v1/sessions").body["sessions"].empty());
  // One request with 50 header lines draws one answer, not 52.
  std::string flood = "BREW / HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 50; ++i)
    flood += "X-Line-" + std::to_string(i) + ": " + cfg.substr(0, 20) + "\r\n";
  const std::string many = RawExchange(d.port(), flood + "\r\n", 2.0);
  std::string rest;
  CHECK(ParseAnswers(many, &rest).size() == 1);
  // The refusal is logged with the client's address.
  const auto wait = Clock::now();
  while (d.log().find("127.0.0.1 \"BREW -\" 400") == std::string::npos && Since(wait) < 2.0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  CHECK(d.log().find("127.0.0.1 \"BREW -\" 400") != std::string::npos);
}
