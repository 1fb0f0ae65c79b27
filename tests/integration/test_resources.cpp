// Requests within the documented limits cost what the limits say: an ensemble's subset and a
// refit's rows are refused before any work (the daemon's peak RSS stays low), the memory of
// large bodies returns once their connections close, and one tenant's queue of heavy acts does
// not delay another tenant's acts. RSS is read from /proc/PID/status.

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

using Clock = std::chrono::steady_clock;

// VmRSS or VmHWM of the process, in MB.
double StatusMb(pid_t pid, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) == 0) return std::stod(line.substr(key.size() + 1)) / 1024.0;
  }
  return -1.0;
}

void CheckError(const Reply& r, int status, const std::string& code, const std::string& part) {
  INFO(r.text);
  CHECK(r.status == status);
  CHECK(r.Code() == code);
  CHECK(r.Message().find(part) != std::string::npos);
}

json Pendulum() {
  return json::parse(
      ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_session.json"));
}

std::string PendulumTransitions() {
  return ReadFile(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_transitions.json");
}

// {"ensemble": {"rows": [[0, 1, ..., n-1] × lists]}} as text.
std::string RowsBody(int lists, int64_t n) {
  std::string text = R"({"ensemble": {"rows": [)";
  for (int m = 0; m < lists; ++m) {
    text += m ? ",[" : "[";
    for (int64_t i = 0; i < n; ++i) {
      if (i) text += ',';
      text += std::to_string(i % 300);
    }
    text += ']';
  }
  return text + "]}}";
}

std::unique_ptr<httplib::Client> Client(int port) {
  auto c = std::make_unique<httplib::Client>("127.0.0.1", port);
  c->set_tcp_nodelay(true);
  c->set_keep_alive(true);
  c->set_read_timeout(300);
  c->set_write_timeout(60);
  return c;
}

struct TokenFile {
  explicit TokenFile(const std::string& text) : dir(MakeTempDir()), path(dir + "/tokens") {
    std::ofstream(path) << text;
  }
  ~TokenFile() { RemoveDir(dir); }
  std::string dir, path;
};

}  // namespace

TEST_CASE("an ensemble's n_subset is bounded: 400 past what is supported, 429 past the fit cells",
          "[resources]") {
  Daemon d;
  json huge = Pendulum();
  huge["model"]["ensemble"] = {{"n_models", 5}, {"n_subset", 1000000000}};
  CheckError(d.Post("/v1/sessions", huge), 400, "invalid_argument",
             "model.ensemble.n_subset is 1000000000; at most 10000000 are supported");
  json large = Pendulum();
  large["model"]["ensemble"] = {{"n_models", 5}, {"n_subset", 1000000}};
  CheckError(d.Post("/v1/sessions", large), 429, "resource_exhausted", "(--max-fit-cells)");
  CHECK(d.Get("/v1/sessions").body["sessions"].empty());
  // The default ensemble of the default buffer is served.
  json fine = Pendulum();
  fine["model"]["ensemble"] = {{"n_models", 20}};
  const std::string id = d.CreateSession(fine);
  REQUIRE(d.PostText("/v1/sessions/" + id + "/transitions", PendulumTransitions()).status == 200);
  CHECK(d.Post("/v1/sessions/" + id + "/refit", json::object()).status == 200);
  // Nothing was ever allocated for a billion rows: the refusals did no work.
  CHECK(StatusMb(d.process().pid(), "VmHWM") < 200);
}

TEST_CASE("a refit's ensemble.rows are bounded by the session and --max-fit-cells", "[resources]") {
  SECTION("three lists of a million rows, longer than the buffer: 400 at once") {
    Daemon d;
    json config = Pendulum();
    config["model"]["ensemble"] = {{"n_models", 3}};
    const std::string id = d.CreateSession(config);
    REQUIRE(d.PostText("/v1/sessions/" + id + "/transitions", PendulumTransitions()).status == 200);
    const json version = d.Get("/v1/sessions/" + id).body["model_version"];
    const std::string body = RowsBody(3, 1000000);
    CheckError(d.PostText("/v1/sessions/" + id + "/refit", body), 400, "invalid_argument",
               "ensemble.rows[0] lists 1000000 rows; a member of this session is fit on at most "
               "100000");
    CHECK(d.Get("/v1/sessions/" + id).body["model_version"] == version);
    // The body's text and its parse, not a fit on three million rows (802 MB before).
    CHECK(StatusMb(d.process().pid(), "VmHWM") < 400);
  }
  SECTION("rows within the buffer, past --max-fit-cells: 429") {
    Daemon d({"--max-fit-cells", "2000000"});
    json config = Pendulum();
    config["model"]["ensemble"] = {{"n_models", 3}, {"n_subset", 100}};
    const std::string id = d.CreateSession(config);
    REQUIRE(d.PostText("/v1/sessions/" + id + "/transitions", PendulumTransitions()).status == 200);
    CheckError(d.PostText("/v1/sessions/" + id + "/refit", RowsBody(3, 100000)), 429,
               "resource_exhausted", "at most 2000000 (--max-fit-cells)");
    CheckError(d.PostText("/v1/sessions/" + id + "/refit", RowsBody(4, 10)), 400,
               "invalid_argument", "ensemble.rows holds 4 lists; this session's ensemble has 3");
    CHECK(d.PostText("/v1/sessions/" + id + "/refit", RowsBody(3, 100)).status == 200);
  }
}

TEST_CASE("a plan whose kernel work is past --max-plan-cost is 429 naming the features",
          "[resources]") {
  Daemon d;
  json config = Pendulum();
  // 42 states, degree 2: 990 features; 20,000 × 500 is within --max-plan-budget.
  config["state_names"] = json::array();
  for (int i = 0; i < 42; ++i) config["state_names"].push_back("s" + std::to_string(i));
  config.erase("angles");
  config["model"]["optimizer"]["threshold"] = 0.0;
  config["cost"] = {{"terms", {{{"state", "s0"}, {"target", 0.0}, {"weight", 1.0}}}}};
  config["buffer"] = {{"capacity", 5000}};
  config["planner"] = {{"kind", "random_shooting"}, {"population", 20000}, {"horizon", 500}};
  CheckError(d.Post("/v1/sessions", config), 429, "resource_exhausted",
             "× (the library's 990 features × 42 states + 50) is");
  CHECK(d.Get("/v1/sessions").body["sessions"].empty());
  config["planner"] = {{"kind", "random_shooting"}, {"population", 400}, {"horizon", 30}};
  CHECK(d.Post("/v1/sessions", config).status == 201);
}

TEST_CASE("the memory of large bodies returns after their connections close", "[resources]") {
  Daemon d;
  json config = LinearConfig();
  config["buffer"] = {{"capacity", 1000}};
  const std::string id = d.CreateSession(config);
  // 150,000 transitions with five digits: ~10.7 MB, within --max-body-bytes.
  std::string body = R"({"transitions": [)";
  for (int i = 0; i < 150000; ++i) {
    const double p = (i % 1000) / 1000.0, v = (i % 777) / 777.0;
    char item[128];
    std::snprintf(item, sizeof item, R"(%s{"x": [%.5f, %.5f], "u": [0.5], "x_next": [%.5f, %.5f]})",
                  i ? "," : "", p, v, p + 0.1 * v, v + 0.05);
    body += item;
  }
  body += "]}";
  REQUIRE(body.size() < (16u << 20));
  const pid_t pid = d.process().pid();
  const double before = StatusMb(pid, "VmRSS");
  {
    std::vector<std::unique_ptr<httplib::Client>> clients;
    for (int c = 0; c < 16; ++c) clients.push_back(Client(d.port()));
    std::vector<std::thread> threads;
    std::vector<int> statuses(16, 0);
    for (int c = 0; c < 16; ++c) {
      threads.emplace_back([&, c] {
        auto r = clients[static_cast<size_t>(c)]->Post("/v1/sessions/" + id + "/transitions", body,
                                                       "application/json");
        statuses[static_cast<size_t>(c)] = r ? r->status : 0;
      });
    }
    for (auto& t : threads) t.join();
    for (int s : statuses) CHECK(s == 200);
    // Every connection is still open (keep-alive) here; the clients close them now.
  }
  std::this_thread::sleep_for(std::chrono::seconds(5));
  const double after = StatusMb(pid, "VmRSS");
  INFO("RSS before " << before << " MB, peak " << StatusMb(pid, "VmHWM") << " MB, 5 s after "
                     << after << " MB");
  CHECK(after - before < 64);
  CHECK(d.Get("/v1/sessions/" + id).body["buffer_size"] == 1000);
}

TEST_CASE("one tenant's queue of heavy acts does not starve another tenant's acts",
          "[resources][slow]") {
  TokenFile tokens("token-of-tenant-a-000000000 a\ntoken-of-tenant-b-000000000 b\n");
  Daemon d({"--tokens", tokens.path});
  const httplib::Headers a = {{"Authorization", "Bearer token-of-tenant-a-000000000"}};
  const httplib::Headers b = {{"Authorization", "Bearer token-of-tenant-b-000000000"}};
  // Tenant a: 42 states, degree 2 (990 features), every coefficient kept: a heavy plan.
  json heavy = Pendulum();
  heavy["state_names"] = json::array();
  for (int i = 0; i < 42; ++i) heavy["state_names"].push_back("s" + std::to_string(i));
  heavy.erase("angles");
  heavy["model"]["optimizer"]["threshold"] = 0.0;
  heavy["refit"] = {{"every", 0}, {"window", 0}, {"min_samples", 0}};
  heavy["buffer"] = {{"capacity", 5000}};
  heavy["cost"] = {{"terms", {{{"state", "s0"}, {"target", 0.0}, {"weight", 1.0}}}}};
  heavy["planner"] = {{"kind", "random_shooting"}, {"population", 1000}, {"horizon", 30}};
  const Reply created = d.Send("POST", "/v1/sessions", heavy.dump(), a);
  REQUIRE(created.status == 201);
  const std::string heavy_id = created.body["id"];
  json batch = json::array();
  uint64_t s = 12345;
  const auto uniform = [&s] {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(s >> 11) * 0x1.0p-53 * 2.0 - 1.0;
  };
  for (int i = 0; i < 1200; ++i) {
    json x = json::array(), x_next = json::array();
    for (int j = 0; j < 42; ++j) {
      const double v = uniform();
      x.push_back(v);
      x_next.push_back(v + 0.01 * uniform());
    }
    batch.push_back({{"x", x}, {"u", {uniform()}}, {"x_next", x_next}});
  }
  REQUIRE(d.Send("POST", "/v1/sessions/" + heavy_id + "/transitions",
                 json({{"transitions", batch}}).dump(), a)
              .status == 200);
  REQUIRE(d.Send("POST", "/v1/sessions/" + heavy_id + "/refit", "{}", a).status == 200);
  const std::string heavy_act = json({{"x", std::vector<double>(42, 0.1)}}).dump();
  const auto timed = [](httplib::Client& c, const std::string& path, const std::string& text,
                        const httplib::Headers& h) {
    const auto t0 = Clock::now();
    auto r = c.Post(path, h, text, "application/json");
    REQUIRE(r);
    REQUIRE(r->status == 200);
    return std::chrono::duration<double>(Clock::now() - t0).count();
  };
  auto probe = Client(d.port());
  double one_heavy = 1e9;
  for (int i = 0; i < 3; ++i) {
    one_heavy =
        std::min(one_heavy, timed(*probe, "/v1/sessions/" + heavy_id + "/act", heavy_act, a));
  }
  // Tenant b: a small session of its own.
  const Reply light = d.Send("POST", "/v1/sessions", LinearConfig().dump(), b);
  REQUIRE(light.status == 201);
  const std::string light_id = light.body["id"];
  REQUIRE(d.Send("POST", "/v1/sessions/" + light_id + "/transitions",
                 EulerTransitions(50, 0.1, 3).dump(), b)
              .status == 200);
  REQUIRE(d.Send("POST", "/v1/sessions/" + light_id + "/refit", "{}", b).status == 200);

  // 16 of tenant a's acts queued on its session for as long as b measures.
  std::atomic<bool> stop{false};
  std::atomic<int> heavy_done{0};
  std::vector<std::thread> hogs;
  for (int h = 0; h < 16; ++h) {
    hogs.emplace_back([&] {
      auto c = Client(d.port());
      while (!stop) {
        auto r = c->Post("/v1/sessions/" + heavy_id + "/act", a, heavy_act, "application/json");
        if (r && r->status == 200) ++heavy_done;
      }
    });
  }
  // Every hog has sent its act: the first ones are done and the rest queued behind them.
  while (heavy_done < 2) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::vector<double> times;
  const std::string light_act = R"({"x": [0.1, 0.0]})";
  for (int i = 0; i < 200; ++i) {
    times.push_back(timed(*probe, "/v1/sessions/" + light_id + "/act", light_act, b));
  }
  const int heavy_during = heavy_done;
  stop = true;
  for (auto& t : hogs) t.join();
  std::sort(times.begin(), times.end());
  const double p99 = times[197];
  INFO("one heavy act " << one_heavy * 1e3 << " ms; tenant b's p50 " << times[100] * 1e3
                        << " ms, p99 " << p99 * 1e3 << " ms, max " << times.back() * 1e3
                        << " ms; heavy acts done " << heavy_during);
  // Starved, b waits behind several heavy acts (8 of them held every request slot before);
  // served, it waits for none: a wide margin either way, whatever the machine's speed.
  CHECK(p99 < one_heavy / 2);
  CHECK(heavy_during >= 2);
}
