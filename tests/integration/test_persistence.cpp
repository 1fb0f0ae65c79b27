// sindyrld --data-dir: a restarted daemon serves every session as it was; DELETE removes the
// files; kill -9 under load with --fsync always loses nothing acknowledged; a torn last log
// record is dropped with a warning; corruption in the middle of a log is refused; snapshots
// replace long logs.

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "daemon.hpp"

using namespace sindyrl_test;

namespace {

namespace fs = std::filesystem;

// A data directory that outlives the daemons started on it.
struct DataDir {
  std::string path = MakeTempDir();
  ~DataDir() { RemoveDir(path); }
  std::string SessionDir(const std::string& id) const { return path + "/sessions/" + id; }
};

std::vector<std::string> Args(const DataDir& dir, const std::string& fsync = "always",
                              std::vector<std::string> more = {}) {
  std::vector<std::string> args = {"--data-dir", dir.path, "--fsync", fsync};
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

json Config(const std::string& kind) {
  json c = LinearConfig();
  c["buffer"] = {{"capacity", 5000}};
  c["refit"] = {{"every", 20}, {"window", 100}, {"min_samples", 10}};
  c["history_limit"] = 4;
  if (kind == "ls") {
    c["model"] = {{"kind", "ls"}, {"library", {{"polynomial_degree", 2}}}};
  } else if (kind == "nn") {
    c["model"] = {{"kind", "nn"},
                  {"nn", {{"hidden", {8, 8}}, {"first_steps", 40}, {"steps", 10}, {"seed", 5}}}};
  } else if (kind == "dqn") {
    c.erase("model");
    c.erase("planner");
    c["agent"] = {{"kind", "dqn"},           {"hidden", {8}},     {"batch_size", 8}, {"actions", 5},
                  {"buffer_capacity", 5000}, {"target_sync", 10}, {"seed", 7}};
  }
  c["name"] = kind;
  return c;
}

// Every stored transition, oldest first, read back in pages.
json AllTransitions(Daemon& d, const std::string& id, int page = 150) {
  json all = json::array();
  while (true) {
    const Reply r =
        d.Get("/v1/sessions/" + id + "/transitions?start=" + std::to_string(all.size()) +
              "&limit=" + std::to_string(page));
    REQUIRE(r.status == 200);
    for (const auto& t : r.body["transitions"]) all.push_back(t);
    if (r.body["transitions"].empty() || all.size() >= r.body["buffer_size"].get<size_t>()) break;
  }
  return all;
}

// What a client can see of a session: compared before and after a restart.
json View(Daemon& d, const std::string& id, const std::string& kind) {
  json v;
  v["session"] = d.Get("/v1/sessions/" + id).body;
  v["model"] = d.Get("/v1/sessions/" + id + "/model").body;
  v["history"] = d.Get("/v1/sessions/" + id + "/model/history").body;
  v["transitions"] = AllTransitions(d, id);
  if (kind == "dqn") {
    for (double p : {-0.7, 0.0, 0.6}) {
      const Reply r =
          d.Post("/v1/sessions/" + id + "/act", {{"x", {p, 0.1}}, {"t", 1.0}, {"greedy", true}});
      REQUIRE(r.status == 200);
      v["act"].push_back(r.body);
    }
  } else {
    const Reply r = d.Post("/v1/sessions/" + id + "/predict",
                           {{"x", {0.2, -0.1}}, {"u", {{0.5}, {-0.5}, {0.25}}}});
    REQUIRE(r.status == 200);
    v["predict"] = r.body;
  }
  return v;
}

}  // namespace

TEST_CASE("a restarted daemon serves every session as it was", "[persistence]") {
  const std::string fsync = GENERATE("always", "batch", "never");
  const int stop = GENERATE(SIGTERM, SIGKILL);
  CAPTURE(fsync, stop);
  DataDir dir;
  const std::vector<std::string> kinds = {"sindy", "ls", "nn", "dqn"};
  std::map<std::string, std::string> ids;
  std::map<std::string, json> before;
  json list;
  {
    Daemon d(Args(dir, fsync));
    for (const auto& kind : kinds) ids[kind] = d.CreateSession(Config(kind));
    for (int i = 0; i < 9; ++i) {
      for (const auto& kind : kinds) {
        const Reply r = d.Post("/v1/sessions/" + ids[kind] + "/transitions",
                               EulerTransitions(13, 0.1, 100 + static_cast<unsigned>(i), i * 1.3));
        REQUIRE(r.status == 200);
      }
    }
    for (const auto& kind : {"sindy", "nn"}) {
      REQUIRE(d.Post("/v1/sessions/" + ids[kind] + "/refit", json::object()).status == 200);
    }
    for (const auto& kind : kinds) before[kind] = View(d, ids[kind], kind);
    list = d.Get("/v1/sessions").body;
    if (stop == SIGTERM) {
      CHECK(d.process().Stop(SIGTERM) == 0);
    } else {
      d.process().Stop(SIGKILL);
    }
  }
  CHECK(before["sindy"]["session"]["model_version"] == 5);  // 4 automatic refits + 1
  CHECK(before["nn"]["history"]["models"].size() == 4);     // history_limit
  CHECK(before["dqn"]["model"]["agent"]["transitions"] == 117);

  Daemon d(Args(dir, fsync));
  CHECK(d.log().find("4 sessions restored (") != std::string::npos);
  // The list as it was, but for what this process saw happen (refit times, act latencies).
  const auto durable = [](json l) {
    for (json& s : l["sessions"]) {
      s.erase("last_refit_at");
      s.erase("act_latency");
    }
    return l;
  };
  const json restored = d.Get("/v1/sessions").body;
  CHECK(durable(restored) == durable(list));
  for (const json& s : restored["sessions"]) CHECK(s["last_refit_at"].is_null());
  for (const auto& kind : kinds) {
    CAPTURE(kind);
    const json after = View(d, ids[kind], kind);
    CHECK(after["session"] == before[kind]["session"]);
    CHECK(after["model"] == before[kind]["model"]);
    CHECK(after["history"] == before[kind]["history"]);
    CHECK(after["transitions"] == before[kind]["transitions"]);
    CHECK(after["transitions"].size() == 117);
    // dqn: the same greedy actions; the others: bitwise the same predictions.
    CHECK(after.value("act", json()) == before[kind].value("act", json()));
    CHECK(after.value("predict", json()) == before[kind].value("predict", json()));
  }
  // And they go on: the next automatic refit comes when it would have.
  for (const auto& kind : {"sindy", "nn"}) {
    const Reply r =
        d.Post("/v1/sessions/" + ids[kind] + "/transitions", EulerTransitions(20, 0.1, 9));
    REQUIRE(r.status == 200);
    CHECK(r.body["refit"] == true);
    CHECK(r.body["model_version"] == before[kind]["model"]["version"].get<int>() + 1);
  }
}

TEST_CASE("DELETE removes the session's files and a restart does not bring it back",
          "[persistence]") {
  DataDir dir;
  std::string kept, gone;
  {
    Daemon d(Args(dir));
    kept = d.CreateSession(Config("sindy"));
    gone = d.CreateSession(Config("nn"));
    for (const auto& id : {kept, gone}) {
      REQUIRE(d.Post("/v1/sessions/" + id + "/transitions", EulerTransitions(30, 0.1, 1)).status ==
              200);
    }
    REQUIRE(fs::exists(dir.SessionDir(gone) + "/config.json"));
    CHECK(d.Delete("/v1/sessions/" + gone).status == 204);
    CHECK_FALSE(fs::exists(dir.SessionDir(gone)));
    CHECK(d.Delete("/v1/sessions/" + gone).status == 404);
    d.process().Stop(SIGKILL);
  }
  size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path + "/sessions")) ++entries;
  CHECK(entries == 1);
  Daemon d(Args(dir));
  CHECK(d.Get("/v1/sessions/" + gone).status == 404);
  CHECK(d.Get("/v1/sessions/" + kept).status == 200);
  CHECK(d.Get("/v1/sessions").body["sessions"].size() == 1);
}

TEST_CASE("kill -9 under concurrent pushes with --fsync always loses nothing acknowledged",
          "[persistence]") {
  DataDir dir;
  constexpr int kSessions = 4, kThreadsPerSession = 2;
  std::vector<std::string> ids;
  auto daemon = std::make_unique<Daemon>(Args(dir, "always", {"--threads", "8"}));
  for (int s = 0; s < kSessions; ++s) ids.push_back(daemon->CreateSession(Config("sindy")));

  // Each client thread pushes batches of 1..4 transitions whose x[0] encodes (thread,
  // sequence number), and remembers how many were acknowledged. The pushes are bounded by
  // count, not time: a session takes at most kThreadsPerSession · kPerClient transitions, less
  // than its capacity, so the ring never drops one, however fast this machine is.
  constexpr int64_t kPerClient = 2000;
  static_assert(kThreadsPerSession * kPerClient < 5000, "Config's buffer capacity");
  struct Client {
    int session = 0;
    int64_t sent = 0, acked = 0;  // transitions
    int64_t in_flight = 0;        // of the batch that got no answer
  };
  std::vector<Client> clients(kSessions * kThreadsPerSession);
  std::atomic<int64_t> acked_so_far{0};
  std::atomic<size_t> finished{0};  // clients that stopped pushing, for whatever reason
  std::vector<std::thread> threads;
  const int port = daemon->port();
  for (size_t k = 0; k < clients.size(); ++k) {
    clients[k].session = static_cast<int>(k) / kThreadsPerSession;
    threads.emplace_back([&, k] {
      Client& c = clients[k];
      httplib::Client http("127.0.0.1", port);
      http.set_tcp_nodelay(true);
      http.set_keep_alive(true);
      http.set_read_timeout(5);
      const std::string path =
          "/v1/sessions/" + ids[static_cast<size_t>(c.session)] + "/transitions";
      for (int batch = 0; c.sent < kPerClient; ++batch) {
        const int n = static_cast<int>(std::min<int64_t>(1 + batch % 4, kPerClient - c.sent));
        json list = json::array();
        for (int i = 0; i < n; ++i) {
          const double tag = static_cast<double>(k) * 1e6 + static_cast<double>(c.sent + i);
          list.push_back({{"x", {tag, 0.5}}, {"u", {0.25}}, {"x_next", {tag + 0.05, 0.525}}});
        }
        const auto r = http.Post(path, json{{"transitions", list}}.dump(), "application/json");
        if (!r || r->status != 200) {
          c.in_flight = n;
          break;
        }
        c.sent += n;
        c.acked += n;
        acked_so_far += n;
      }
      ++finished;
    });
  }
  // Kill the daemon mid-flight: once half of the pushes are acknowledged (a count, so the
  // other half is still to come on a fast machine as on a slow one).
  const int64_t kill_at = static_cast<int64_t>(clients.size()) * kPerClient / 2;
  while (acked_so_far < kill_at && finished < clients.size()) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  daemon->process().Stop(SIGKILL);
  for (auto& t : threads) t.join();
  daemon.reset();
  int cut = 0;  // clients the kill stopped before their last push
  for (const Client& c : clients) cut += c.acked < kPerClient;
  CHECK(cut > 0);

  Daemon d(Args(dir));
  int64_t acked = 0, recovered = 0, unacked_found = 0, attempted = 0;
  for (int s = 0; s < kSessions; ++s) {
    const json stored = AllTransitions(d, ids[static_cast<size_t>(s)], 5000);
    recovered += static_cast<int64_t>(stored.size());
    // Nothing evicted: every transition the session took is still in its buffer.
    const Reply page =
        d.Get("/v1/sessions/" + ids[static_cast<size_t>(s)] + "/transitions?limit=1");
    REQUIRE(page.body["total_pushed"].get<size_t>() == stored.size());
    std::map<size_t, int64_t> next;  // per client: the sequence number expected next
    for (const auto& t : stored) {
      const double tag = t["x"][0].get<double>();
      const auto k = static_cast<size_t>(tag / 1e6);
      const auto seq = static_cast<int64_t>(tag - static_cast<double>(k) * 1e6);
      REQUIRE(k < clients.size());
      CHECK(clients[k].session == s);
      CHECK(seq == next[k]);  // in order, no gaps, no duplicates
      next[k] = seq + 1;
      CHECK(t["x_next"][0].get<double>() == tag + 0.05);
    }
    for (size_t k = 0; k < clients.size(); ++k) {
      if (clients[k].session != s) continue;
      const Client& c = clients[k];
      CAPTURE(k, c.acked, c.in_flight, next[k]);
      // Every acknowledged transition is there; beyond them, at most the unanswered batch.
      CHECK(next[k] >= c.acked);
      CHECK(next[k] <= c.acked + c.in_flight);
      unacked_found += next[k] - c.acked;
    }
  }
  for (const Client& c : clients) {
    acked += c.acked;
    attempted += c.acked + c.in_flight;
  }
  std::printf(
      "kill -9 under load (--fsync always, %d sessions, %d clients): %lld transitions sent, "
      "%lld acknowledged, %lld recovered (%lld written but never acknowledged)\n",
      kSessions, kSessions * kThreadsPerSession, static_cast<long long>(attempted),
      static_cast<long long>(acked), static_cast<long long>(recovered),
      static_cast<long long>(unacked_found));
  CHECK(acked > 0);
  CHECK(recovered == acked + unacked_found);
}

TEST_CASE("a torn or damaged last record is dropped with a warning, the rest intact",
          "[persistence]") {
  const std::string damage = GENERATE("truncate", "flip");
  CAPTURE(damage);
  DataDir dir;
  std::string id;
  json model, first;
  {
    Daemon d(Args(dir));
    id = d.CreateSession(LinearConfig());  // manual refits: the last record is the last push
    for (int i = 0; i < 5; ++i) {
      REQUIRE(
          d.Post("/v1/sessions/" + id + "/transitions", EulerTransitions(10, 0.1, i, i)).status ==
          200);
      if (i == 2) REQUIRE(d.Post("/v1/sessions/" + id + "/refit", json::object()).status == 200);
    }
    model = d.Get("/v1/sessions/" + id + "/model").body;
    first = AllTransitions(d, id);
    REQUIRE(first.size() == 50);
    CHECK(d.process().Stop(SIGTERM) == 0);
  }
  const std::string log = dir.SessionDir(id) + "/log-0.bin";
  const auto size = fs::file_size(log);
  if (damage == "truncate") {
    fs::resize_file(log, size - 7);
  } else {
    std::fstream f(log, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size - 100));  // inside the last batch's doubles
    f.put('\x7f');
  }
  // The last record: 13 bytes of header, 8 of counts, 10 transitions of 6 doubles.
  const auto last_record = 13 + 8 + 10 * 6 * 8;
  {
    Daemon d(Args(dir));
    const std::string text = d.log();
    CHECK(text.find("session " + id + ": dropped a torn last record of " +
                    std::to_string(damage == "truncate" ? last_record - 7 : last_record) +
                    " bytes") != std::string::npos);
    CHECK(text.find("1 torn tails dropped") != std::string::npos);
    const json after = AllTransitions(d, id);
    CHECK(after == json(std::vector<json>(first.begin(), first.begin() + 40)));
    CHECK(d.Get("/v1/sessions/" + id + "/model").body == model);
    // The log goes on after the cut.
    REQUIRE(d.Post("/v1/sessions/" + id + "/transitions", EulerTransitions(3, 0.1, 77)).status ==
            200);
    d.process().Stop(SIGKILL);
  }
  Daemon d(Args(dir));
  CHECK(d.log().find("0 torn tails dropped") != std::string::npos);
  CHECK(AllTransitions(d, id).size() == 43);
}

TEST_CASE("a damaged record in the middle of a log stops the daemon from starting",
          "[persistence]") {
  DataDir dir;
  std::string id;
  {
    Daemon d(Args(dir));
    id = d.CreateSession(LinearConfig());
    for (int i = 0; i < 3; ++i) {
      REQUIRE(d.Post("/v1/sessions/" + id + "/transitions", EulerTransitions(10, 0.1, i)).status ==
              200);
    }
    d.process().Stop(SIGTERM);
  }
  const std::string log = dir.SessionDir(id) + "/log-0.bin";
  {
    std::fstream f(log, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(8 + 13 + 40);  // inside the first record's doubles
    f.put('\x7f');
  }
  std::string output;
  std::vector<std::string> args = {"--port", "0"};
  for (const std::string& a : Args(dir)) args.push_back(a);
  CHECK(RunDaemonToExit(args, &output) == 1);
  CHECK(output.find(log + " is corrupt at byte 8") != std::string::npos);
  CHECK(output.find("truncate -s 8") != std::string::npos);
}

TEST_CASE("snapshots replace long logs and restore the same state", "[persistence]") {
  DataDir dir;
  std::string id;
  json before;
  {
    Daemon d(Args(dir, "always", {"--snapshot-bytes", "4096"}));
    json c = Config("sindy");
    c["buffer"] = {{"capacity", 60}};
    id = d.CreateSession(c);
    for (int i = 0; i < 40; ++i) {
      REQUIRE(d.Post("/v1/sessions/" + id + "/transitions",
                     EulerTransitions(7, 0.1, static_cast<unsigned>(i), i * 0.7))
                  .status == 200);
    }
    before = View(d, id, "sindy");
    d.process().Stop(SIGKILL);
  }
  int snapshots = 0, logs = 0;
  for (const auto& e : fs::directory_iterator(dir.SessionDir(id))) {
    const std::string name = e.path().filename();
    snapshots += name.rfind("snapshot-", 0) == 0;
    logs += name.rfind("log-", 0) == 0;
    if (name.rfind("log-", 0) == 0) CHECK(fs::file_size(e.path()) < 8192);
  }
  CHECK(snapshots == 1);  // the older generations are gone
  CHECK(logs == 1);
  Daemon d(Args(dir));
  const json after = View(d, id, "sindy");
  CHECK(after == before);
  CHECK(after["transitions"].size() == 60);
  const Reply page = d.Get("/v1/sessions/" + id + "/transitions?limit=1");
  CHECK(page.body["total_pushed"] == 280);
}

TEST_CASE("GET transitions validates its query parameters", "[persistence]") {
  Daemon d;  // also without --data-dir
  const std::string id = d.CreateSession(LinearConfig());
  REQUIRE(d.Post("/v1/sessions/" + id + "/transitions", EulerTransitions(5, 0.1, 1)).status == 200);
  const std::string base = "/v1/sessions/" + id + "/transitions";
  Reply r = d.Get(base);
  CHECK(r.status == 200);
  CHECK(r.body["transitions"].size() == 5);
  CHECK(r.body["start"] == 0);
  CHECK(r.body["buffer_size"] == 5);
  CHECK(r.body["total_pushed"] == 5);
  CHECK(r.body["transitions"][0] == EulerTransitions(5, 0.1, 1)["transitions"][0]);
  r = d.Get(base + "?start=4&limit=10");
  CHECK(r.body["transitions"].size() == 1);
  CHECK(d.Get(base + "?start=9").body["transitions"].empty());
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"?start=-1", "start must be an integer"},
      {"?limit=0", "limit must be from 1 to 10000, not 0"},
      {"?limit=10001", "limit must be from 1 to 10000"},
      {"?limit=2.5", "limit must be an integer"},
      {"?start=1&start=2", "start is given more than once"},
      {"?offset=3", "'offset' is not a query parameter"}};
  for (const auto& [query, message] : bad) {
    CAPTURE(query);
    r = d.Get(base + query);
    CHECK(r.status == 400);
    CHECK(r.Code() == "invalid_argument");
    CHECK(r.Message().find(message) != std::string::npos);
  }
  CHECK(d.Get("/v1/sessions/nope/transitions").status == 404);
}
