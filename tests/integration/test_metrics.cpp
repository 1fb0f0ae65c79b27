// GET /metrics: the Prometheus text format (parsed here line by line, as a scraper would),
// and counters that move with the requests, refits and transitions they count.

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <thread>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

struct Sample {
  std::string name;
  std::map<std::string, std::string> labels;
  double value = 0.0;
};

struct Exposition {
  std::map<std::string, std::string> type;  // family → counter, gauge, histogram, ...
  std::set<std::string> help;
  std::vector<Sample> samples;

  // The value of the one sample with this name and these labels (among others); NaN if none.
  double Value(const std::string& name, const std::map<std::string, std::string>& labels = {}) {
    double found = std::nan("");
    int matches = 0;
    for (const Sample& s : samples) {
      if (s.name != name) continue;
      bool all = true;
      for (const auto& [k, v] : labels) {
        const auto it = s.labels.find(k);
        all = all && it != s.labels.end() && it->second == v;
      }
      if (all && s.labels.size() == labels.size()) {
        found = s.value;
        ++matches;
      }
    }
    return matches == 1 ? found : std::nan("");
  }
  double ValueOr0(const std::string& name, const std::map<std::string, std::string>& labels) {
    const double v = Value(name, labels);
    return std::isnan(v) ? 0.0 : v;
  }
};

// The family a sample belongs to: histograms add _bucket, _sum and _count.
std::string Family(const std::string& name, const std::map<std::string, std::string>& type) {
  for (const char* suffix : {"_bucket", "_sum", "_count"}) {
    const std::string s = suffix;
    if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0) {
      const std::string base = name.substr(0, name.size() - s.size());
      const auto it = type.find(base);
      if (it != type.end() && it->second == "histogram") return base;
    }
  }
  return name;
}

double ParseValue(const std::string& text) {
  if (text == "+Inf") return INFINITY;
  if (text == "-Inf") return -INFINITY;
  if (text == "NaN") return NAN;
  size_t used = 0;
  const double v = std::stod(text, &used);
  REQUIRE(used == text.size());
  return v;
}

// Checks the text format (version 0.0.4) strictly and returns what it holds.
Exposition Parse(const std::string& text) {
  Exposition e;
  REQUIRE(!text.empty());
  REQUIRE(text.back() == '\n');
  const std::regex help(R"(# HELP ([a-zA-Z_:][a-zA-Z0-9_:]*) \S.*)");
  const std::regex type(
      R"(# TYPE ([a-zA-Z_:][a-zA-Z0-9_:]*) (counter|gauge|histogram|summary|untyped))");
  const std::regex sample(R"(([a-zA-Z_:][a-zA-Z0-9_:]*)(\{(.*)\})? (\S+))");
  const std::regex label(R"(([a-zA-Z_][a-zA-Z0-9_]*)="((?:[^"\\\n]|\\[\\"n])*)\"(,|$))");
  std::set<std::string> seen_families;  // samples of a family must be contiguous
  std::string current;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    CAPTURE(line);
    std::smatch m;
    if (std::regex_match(line, m, help)) {
      CHECK(e.help.insert(m[1]).second);  // once per family
      continue;
    }
    if (std::regex_match(line, m, type)) {
      CHECK(e.type.emplace(m[1], m[2]).second);
      CHECK(e.help.count(m[1]) == 1);  // HELP first, as the reference client writes them
      continue;
    }
    REQUIRE(std::regex_match(line, m, sample));
    Sample s;
    s.name = m[1];
    s.value = ParseValue(m[4]);
    std::string labels = m[3];
    while (!labels.empty()) {
      std::smatch l;
      REQUIRE(std::regex_search(labels, l, label, std::regex_constants::match_continuous));
      CHECK(s.labels.emplace(l[1], l[2]).second);
      labels = l.suffix();
    }
    const std::string family = Family(s.name, e.type);
    CHECK(e.type.count(family) == 1);  // TYPE before the first sample
    if (family != current) {
      CHECK(seen_families.insert(family).second);
      current = family;
    }
    e.samples.push_back(s);
  }
  // Histograms: cumulative buckets ending in +Inf, which equals _count; a _sum per series.
  for (const auto& [family, kind] : e.type) {
    if (kind != "histogram") continue;
    std::map<std::string, std::vector<std::pair<double, double>>> series;  // labels → (le, n)
    for (const Sample& s : e.samples) {
      if (s.name != family + "_bucket") continue;
      std::map<std::string, std::string> rest = s.labels;
      REQUIRE(rest.count("le") == 1);
      const double le = ParseValue(rest["le"]);
      rest.erase("le");
      std::string key;
      for (const auto& [k, v] : rest) key += k + "=" + v + ",";
      series[key].emplace_back(le, s.value);
    }
    for (const auto& [key, buckets] : series) {
      CAPTURE(family, key);
      REQUIRE(!buckets.empty());
      for (size_t i = 1; i < buckets.size(); ++i) {
        CHECK(buckets[i].first > buckets[i - 1].first);
        CHECK(buckets[i].second >= buckets[i - 1].second);
      }
      CHECK(std::isinf(buckets.back().first));
      double count = NAN, sum = NAN;
      for (const Sample& s : e.samples) {
        std::string k;
        for (const auto& [n, v] : s.labels) k += n + "=" + v + ",";
        if (k != key) continue;
        if (s.name == family + "_count") count = s.value;
        if (s.name == family + "_sum") sum = s.value;
      }
      CHECK(count == buckets.back().second);
      CHECK(sum >= 0.0);
    }
  }
  return e;
}

Exposition Scrape(Daemon& d, const httplib::Headers& auth = {}) {
  const Reply r = d.Send("GET", "/metrics", "", auth);
  INFO(r.text);
  REQUIRE(r.status == 200);
  CHECK(r.Header("Content-Type").rfind("text/plain; version=0.0.4", 0) == 0);
  return Parse(r.text);
}

std::string S(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + id + rest;
}

const std::string kAct = "/v1/sessions/{id}/act";

}  // namespace

TEST_CASE("metrics are valid Prometheus text with the documented families", "[metrics]") {
  Daemon d;
  Exposition e = Scrape(d);
  for (const auto& [family, kind] : std::vector<std::pair<std::string, std::string>>{
           {"sindyrld_build_info", "gauge"},
           {"sindyrld_start_time_seconds", "gauge"},
           {"sindyrld_requests_total", "counter"},
           {"sindyrld_request_duration_seconds", "histogram"},
           {"sindyrld_auth_failures_total", "counter"},
           {"sindyrld_sessions", "gauge"},
           {"sindyrld_transitions_stored", "gauge"},
           {"sindyrld_transitions_accepted_total", "counter"},
           {"sindyrld_refits_total", "counter"},
           {"sindyrld_fit_seconds_total", "counter"},
           {"sindyrld_connections_open", "gauge"},
           {"sindyrld_connections_accepted_total", "counter"},
           {"sindyrld_connections_refused_total", "counter"},
           {"sindyrld_connections_closed_total", "counter"}}) {
    CAPTURE(family);
    CHECK(e.type[family] == kind);
  }
  CHECK(e.Value("sindyrld_build_info",
                {{"version", e.samples[0].labels["version"]}, {"api", "v1"}}) == 1);
  CHECK(e.Value("sindyrld_sessions") == 0);
  CHECK(e.Value("sindyrld_connections_open") >= 1);  // this scrape's own
}

TEST_CASE("requests, sessions, transitions, refits and fit seconds move the counters",
          "[metrics]") {
  Daemon d;
  Exposition before = Scrape(d);
  const std::string id = d.CreateSession(LinearConfig());
  REQUIRE(d.Post(S(id, "/transitions"), EulerTransitions(30, 0.1, 1)).status == 200);
  REQUIRE(d.Post(S(id, "/refit"), json::object()).status == 200);
  for (int i = 0; i < 3; ++i) REQUIRE(d.Post(S(id, "/act"), {{"x", {0.1, 0.0}}}).status == 200);
  REQUIRE(d.Post(S(id, "/act"), {{"x", {0.1}}}).status == 400);
  REQUIRE(d.Get("/v1/sessions/nope/model").status == 404);
  REQUIRE(d.Get("/no/such/route").status == 404);
  // A session that refits by itself: every 10 transitions once 10 are stored.
  json autofit = LinearConfig();
  autofit["refit"] = {{"every", 10}, {"window", 0}, {"min_samples", 10}};
  const std::string auto_id = d.CreateSession(autofit);
  const Reply pushed = d.Post(S(auto_id, "/transitions"), EulerTransitions(12, 0.1, 2));
  REQUIRE(pushed.status == 200);
  REQUIRE(pushed.body["refit"] == true);
  const Reply step = d.Post(
      S(auto_id, "/step"),
      {{"transition", {{"x", {0.0, 0.0}}, {"u", {0.5}}, {"x_next", {0.0, 0.05}}}}, {"t", 1.3}});
  REQUIRE(step.status == 200);

  Exposition after = Scrape(d);
  const auto delta = [&](const std::string& name, const std::map<std::string, std::string>& l) {
    return after.ValueOr0(name, l) - before.ValueOr0(name, l);
  };
  const auto requests = [&](const std::string& route, const std::string& method, int status) {
    return delta("sindyrld_requests_total",
                 {{"route", route}, {"method", method}, {"status", std::to_string(status)}});
  };
  CHECK(requests("/v1/sessions", "POST", 201) == 2);
  CHECK(requests("/v1/sessions/{id}/transitions", "POST", 200) == 2);
  CHECK(requests("/v1/sessions/{id}/refit", "POST", 200) == 1);
  CHECK(requests(kAct, "POST", 200) == 3);
  CHECK(requests(kAct, "POST", 400) == 1);
  CHECK(requests("/v1/sessions/{id}/step", "POST", 200) == 1);
  CHECK(requests("/v1/sessions/{id}/model", "GET", 404) == 1);
  CHECK(requests("unmatched", "GET", 404) == 1);
  CHECK(requests("/metrics", "GET", 200) == 1);  // the first scrape
  // Latency histograms count the same requests.
  CHECK(delta("sindyrld_request_duration_seconds_count", {{"route", kAct}}) == 4);
  CHECK(delta("sindyrld_request_duration_seconds_count", {{"route", "/v1/sessions/{id}/refit"}}) ==
        1);
  CHECK(delta("sindyrld_request_duration_seconds_bucket", {{"route", kAct}, {"le", "+Inf"}}) == 4);
  CHECK(delta("sindyrld_request_duration_seconds_sum", {{"route", kAct}}) > 0);
  // Gauges and counters of the work itself.
  CHECK(after.Value("sindyrld_sessions") == 2);
  CHECK(after.Value("sindyrld_transitions_stored") == 30 + 12 + 1);
  CHECK(delta("sindyrld_transitions_accepted_total", {}) == 30 + 12 + 1);
  CHECK(delta("sindyrld_refits_total", {}) == 2);  // the explicit one and the automatic one
  CHECK(delta("sindyrld_fit_seconds_total", {}) > 0);
  // Raw paths never become labels.
  const std::string text = d.Get("/metrics").text;
  CHECK(text.find(id) == std::string::npos);
  CHECK(text.find("/no/such/route") == std::string::npos);
  CHECK(text.find("nope") == std::string::npos);

  REQUIRE(d.Delete(S(id)).status == 204);
  Exposition deleted = Scrape(d);
  CHECK(deleted.Value("sindyrld_sessions") == 1);
  CHECK(deleted.Value("sindyrld_transitions_stored") == 13);
  CHECK(deleted.Value("sindyrld_refits_total") == after.Value("sindyrld_refits_total"));
}

TEST_CASE("with --tokens metrics need a token and name no tenant", "[metrics]") {
  const std::string dir = MakeTempDir();
  const std::string path = dir + "/tokens";
  std::ofstream(path) << "metrics-scraper-token-000 prometheus\nalice-token-0123456789ab alice\n";
  {
    Daemon d({"--tokens", path});
    REQUIRE(d.Get("/metrics").status == 401);
    REQUIRE(d.Send("GET", "/v1/sessions", "", {{"Authorization", "Bearer wrong-token-0000000000"}})
                .status == 401);
    const httplib::Headers alice = {{"Authorization", "Bearer alice-token-0123456789ab"}};
    REQUIRE(d.Send("POST", "/v1/sessions", LinearConfig().dump(), alice).status == 201);
    const httplib::Headers scraper = {{"Authorization", "Bearer metrics-scraper-token-000"}};
    // A request is counted after its answer is written, and a 401 closes its connection, so
    // the scrape (on another connection, another thread) may come first: wait for it.
    Exposition e = Scrape(d, scraper);
    for (int i = 0; i < 100 && std::isnan(e.Value(
                                   "sindyrld_requests_total",
                                   {{"route", "/metrics"}, {"method", "GET"}, {"status", "401"}}));
         ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      e = Scrape(d, scraper);
    }
    CHECK(e.Value("sindyrld_auth_failures_total", {{"reason", "missing"}}) == 1);
    CHECK(e.Value("sindyrld_auth_failures_total", {{"reason", "invalid"}}) == 1);
    CHECK(e.Value("sindyrld_sessions") == 1);
    CHECK(e.Value("sindyrld_requests_total",
                  {{"route", "/metrics"}, {"method", "GET"}, {"status", "401"}}) == 1);
    const std::string text = d.Send("GET", "/metrics", "", scraper).text;
    CHECK(text.find("alice") == std::string::npos);
    CHECK(text.find("prometheus") == std::string::npos);
  }
  RemoveDir(dir);
}
