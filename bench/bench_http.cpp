// Benchmarks against a real sindyrld on loopback, keep-alive with TCP_NODELAY: act round trips
// (p50/p99) for one client, against the same session's in-process plan time (SINDy, and the
// NN model at 500 × 20), and for 8 concurrent clients; the same for a dyna session acting by
// its [64, 64] policy (8 clients on one shared session and on one each); ingest rates in
// batches of 1 and 1,000; a refit round trip at 200,000 transitions; the daemon's resident
// memory with 1,000 sessions of 10,000 transitions.
//
//   sindyrl_bench_http [--daemon PATH] [--threads N] [--out FILE] [--quick]
//                      [--only act,act_nn,concurrent,policy,ingest,refit,memory] [--port P]
//
// act runs every one-client act scenario; act_nn only the two the NN / SINDy ratio needs;
// policy the dyna ones (one client and 8).
// --port P uses a daemon already listening on 127.0.0.1:P (to run it under a profiler); the
// memory scenario always starts its own.
//
// Writes one JSON object (to --out, and a summary to stdout). --quick shrinks every scenario
// (for a smoke run); the figures in docs/performance.md come from a full run.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "bench_problems.hpp"
#include "bench_transport.hpp"
#include "codec/session_config_codec.hpp"
#include "session/session.hpp"

namespace sindyrl::bench {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// User + system CPU seconds of a process, all its threads ("self" for this one), from
// /proc/PID/stat; -1 when unreadable.
double CpuSeconds(const std::string& pid) {
  std::ifstream in("/proc/" + pid + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t paren = stat.rfind(')');  // the command name may hold spaces
  if (paren == std::string::npos) return -1;
  std::istringstream fields(stat.substr(paren + 2));
  std::string skip;
  for (int i = 3; i < 14; ++i) fields >> skip;  // state .. cmajflt: fields 3 to 13
  long utime = 0, stime = 0;
  if (!(fields >> utime >> stime)) return -1;
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// The 1-minute load average: the machine is shared, so a throughput needs it beside it.
double LoadAverage() {
  std::ifstream in("/proc/loadavg");
  double load = -1;
  in >> load;
  return load;
}

// ---- the daemon ------------------------------------------------------------------------------

class Daemon {
 public:
  Daemon(const std::string& binary, int threads) {
    char dir[] = "/tmp/sindyrl-bench-XXXXXX";
    if (!mkdtemp(dir)) throw std::runtime_error("mkdtemp failed");
    dir_ = dir;
    const std::string port_file = dir_ + "/port";
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      const std::string t = std::to_string(threads);
      execl(binary.c_str(), binary.c_str(), "--port", "0", "--port-file", port_file.c_str(),
            "--threads", t.c_str(), "--log-level", "warn", static_cast<char*>(nullptr));
      std::perror("exec sindyrld");
      _exit(127);
    }
    for (int i = 0; i < 1000 && port_ == 0; ++i) {
      std::ifstream in(port_file);
      if (!(in >> port_)) port_ = 0;
      if (port_ == 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) throw std::runtime_error(binary + " exited");
    }
    if (port_ == 0) throw std::runtime_error(binary + " wrote no port file");
  }
  ~Daemon() {
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    std::remove((dir_ + "/port").c_str());
    rmdir(dir_.c_str());
  }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  // VmRSS / VmHWM from /proc, in KiB.
  long Status(const char* key) const {
    std::ifstream in("/proc/" + std::to_string(pid_) + "/status");
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind(key, 0) == 0) return std::stol(line.substr(std::strlen(key) + 1));
    }
    return -1;
  }

 private:
  std::string dir_;
  pid_t pid_ = -1;
  int port_ = 0;
};

// ---- request bodies --------------------------------------------------------------------------

struct SessionSpec {
  int population = 500, horizon = 20;
  int64_t capacity = 100000;
  int64_t every = 25, window = 400;
  bool nn = false;    // model.kind nn with its defaults (4-64-64-3) instead of SINDy
  bool dyna = false;  // agent.kind dyna acting by its policy (DynaAgent)
};

// A [64, 64] tanh PPO policy that serves act. train sync with one PPO iteration (4,000
// surrogate steps) per fit: the push that fits the first model returns with a policy trained,
// a second or two later, and acts never race a training.
json DynaAgent() {
  return {{"kind", "dyna"},
          {"policy",
           {{"trainer", "ppo"},
            {"hidden", {64, 64}},
            {"activation", "tanh"},
            {"seed", 1},
            {"train", "sync"},
            {"steps_per_fit", 4000},
            {"act", "policy"}}}};
}

// The API's pendulum example (SINDy, degree 2, random shooting) with the given sizes.
json PendulumSession(const SessionSpec& s) {
  json config = json::parse(R"({
    "name": "bench-pendulum",
    "state_names": ["cos_th", "sin_th", "thdot"], "action_names": ["u"], "dt": 0.05,
    "action_bounds": {"low": [-4], "high": [4]},
    "angles": [{"cos": "cos_th", "sin": "sin_th"}],
    "model": {"kind": "sindy", "library": {"polynomial_degree": 2},
              "optimizer": {"threshold": 0.05, "alpha": 1e-4}},
    "cost": {"terms": [
      {"angle": {"cos": "cos_th", "sin": "sin_th"}, "target": 3.141592653589793, "weight": 1.0},
      {"state": "thdot", "target": 0.0, "weight": 0.1},
      {"action": "u", "weight": 0.001}]}})");
  config.update({{"planner",
                  {{"kind", "random_shooting"},
                   {"population", s.population},
                   {"horizon", s.horizon},
                   {"seed", 1}}},
                 {"buffer", {{"capacity", s.capacity}}},
                 {"refit", {{"every", s.every}, {"window", s.window}, {"min_samples", 100}}}});
  if (s.nn) config["model"] = {{"kind", "nn"}};
  if (s.dyna) config["agent"] = DynaAgent();
  return config;
}

void AppendVector(std::string* out, const Eigen::VectorXd& v) {
  char buf[32];
  *out += '[';
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.17g", i ? "," : "", v(i));
    *out += buf;
  }
  *out += ']';
}

std::string TransitionsBody(const std::vector<Transition>& all, size_t begin, size_t count) {
  std::string body = "{\"transitions\":[";
  for (size_t i = begin; i < begin + count; ++i) {
    body += i == begin ? "{\"x\":" : ",{\"x\":";
    AppendVector(&body, all[i].x);
    body += ",\"u\":";
    AppendVector(&body, all[i].u);
    body += ",\"x_next\":";
    AppendVector(&body, all[i].x_next);
    body += '}';
  }
  return body + "]}";
}

std::string ActBody(const Eigen::VectorXd& x, double t) {
  std::string body = "{\"x\":";
  AppendVector(&body, x);
  char buf[48];
  std::snprintf(buf, sizeof buf, ",\"t\":%.17g}", t);
  return body + buf;
}

// ---- helpers ---------------------------------------------------------------------------------

json Expect(const HttpReply& r, int status, const std::string& what) {
  if (r.status != status) {
    throw std::runtime_error(what + ": HTTP " + std::to_string(r.status) + " " + r.body);
  }
  return r.body.empty() ? json() : json::parse(r.body);
}

std::string CreateSession(BenchClient& c, const json& config) {
  return Expect(c.Post("/v1/sessions", config.dump()), 201, "create session")["id"];
}

struct Percentiles {
  double p50 = 0, p99 = 0, max = 0, mean = 0;
  size_t count = 0, over_20ms = 0;
};

Percentiles Summarise(std::vector<double> ms) {
  Percentiles p;
  if (ms.empty()) return p;
  std::sort(ms.begin(), ms.end());
  const auto at = [&](double q) {
    return ms[static_cast<size_t>(q * static_cast<double>(ms.size() - 1) + 0.5)];
  };
  p.p50 = at(0.50);
  p.p99 = at(0.99);
  p.max = ms.back();
  p.count = ms.size();
  double sum = 0;
  for (double v : ms) {
    sum += v;
    if (v > 20.0) ++p.over_20ms;
  }
  p.mean = sum / static_cast<double>(ms.size());
  return p;
}

json ToJson(const Percentiles& p) {
  return {{"p50_ms", p.p50},   {"p99_ms", p.p99},  {"max_ms", p.max},
          {"mean_ms", p.mean}, {"count", p.count}, {"over_20ms", p.over_20ms}};
}

struct Options {
  std::string daemon = SINDYRLD_PATH;
  int threads = 16;
  bool quick = false;
  std::set<std::string> only;
  std::string out;
  int port = 0;          // a daemon already running (e.g. under a profiler); 0: start one
  pid_t daemon_pid = 0;  // the daemon this run started (its CPU time per act); 0: unknown
  bool Run(const std::string& name) const { return only.empty() || only.count(name) > 0; }
};

// ---- scenarios -------------------------------------------------------------------------------

// What an act scenario runs on: the session's config, what every answer must say acted
// ("planner", "policy") and the seed of the 400 pendulum transitions pushed and acted on.
struct ActLoad {
  json config;
  std::string source;
  uint64_t seed = 0;
};

// Creates a session of `config`, pushes `body` (which fits the first model) and checks that the
// session answers acts from `source`'s side: a fitted model, and for a dyna policy a trained one.
std::string PreparedSession(BenchClient& c, const ActLoad& load, const std::string& body) {
  const std::string id = CreateSession(c, load.config);
  const json pushed = Expect(c.Post("/v1/sessions/" + id + "/transitions", body), 200, "push");
  if (pushed["model_version"].get<int>() < 1) throw std::runtime_error("act: no model fitted");
  if (load.source == "policy") {
    // train: sync, so the push returned after the training; 409 here means it trained nothing.
    const json p = Expect(c.Get("/v1/sessions/" + id + "/policy"), 200, "GET policy");
    if (p["policy_version"].get<int>() < 1) throw std::runtime_error("act: no policy trained");
  }
  return id;
}

// Bodies prepared before the timing: the client thread spends its share of the two cores on
// the round trip, not on formatting numbers.
std::vector<std::string> ActBodies(const std::vector<Transition>& data) {
  std::vector<std::string> bodies;
  for (size_t i = 0; i < data.size(); ++i)
    bodies.push_back(ActBody(data[i].x_next, 0.05 * static_cast<double>(i)));
  return bodies;
}

// One client: `n` HTTP act round trips and as many GET /healthz (the floor), then the same
// config and data acting through Session::Act in process (the act without HTTP and JSON).
json ActRoundTrips(int port, const ActLoad& load, int n) {
  const std::vector<Transition> data = PendulumTransitions(400, 0.01, load.seed);
  const std::vector<std::string> acts = ActBodies(data);
  BenchClient c("127.0.0.1", port);
  const std::string id = PreparedSession(c, load, TransitionsBody(data, 0, data.size()));
  const std::string path = "/v1/sessions/" + id + "/act";
  std::vector<double> http, health, local;
  for (int i = -100; i < n; ++i) {
    const auto t0 = Clock::now();
    const HttpReply r = c.Post(path, acts[static_cast<size_t>(i + 100) % 400]);
    const auto t1 = Clock::now();
    const json j = Expect(r, 200, "act");
    if (j["source"] != load.source) throw std::runtime_error("act: source " + j["source"].dump());
    if (i >= 0) http.push_back(Ms(t1 - t0));
  }
  for (int i = -100; i < n; ++i) {
    const auto t0 = Clock::now();
    const HttpReply r = c.Get("/healthz");
    const auto t1 = Clock::now();
    Expect(r, 200, "healthz");
    if (i >= 0) health.push_back(Ms(t1 - t0));
  }

  // Parsed from the text, as the daemon does (in-memory integers are signed, wire ones not).
  Session session(
      "local", ParseSessionConfig(json::parse(load.config.dump()), sindyrl::ConfigSource::kRequest),
      0.0);
  session.AddTransitions(data, std::vector<bool>(data.size(), false));
  if (session.model_version() < 1) throw std::runtime_error("act: no local model");
  for (int i = -100; i < n; ++i) {
    const Eigen::VectorXd& x = data[static_cast<size_t>((i + 100) % 400)].x_next;
    const auto t0 = Clock::now();
    const ActResult r = session.Act(x, 0.05 * ((i + 100) % 400), ActOptions{});
    const auto t1 = Clock::now();
    if (r.source != load.source) throw std::runtime_error("act: local source " + r.source);
    if (i >= 0) local.push_back(Ms(t1 - t0));
  }
  const Percentiles h = Summarise(http), l = Summarise(local), g = Summarise(health);
  return {{"http", ToJson(h)},
          {"in_process", ToJson(l)},
          {"healthz", ToJson(g)},
          {"overhead_p50_ms", h.p50 - l.p50}};
}

// One client planning: the API's pendulum example at population × horizon, SINDy or NN.
json ActSingle(const Options& o, int port, int population, int horizon, bool nn = false) {
  SessionSpec spec;
  spec.population = population;
  spec.horizon = horizon;
  spec.nn = nn;
  // The NN plan costs several SINDy plans: fewer acts keep the scenario to seconds.
  const int n = o.quick ? 200 : (nn || population * horizon >= 10000 ? 3000 : 10000);
  json r = ActRoundTrips(port, ActLoad{PendulumSession(spec), "planner", 21}, n);
  r.update({{"model", nn ? "nn" : "sindy"}, {"population", population}, {"horizon", horizon}});
  return r;
}

// One client thread's timed loop: acts on `path` until `end`, each answer 200 from `source`.
// A substring test, not a parse: the client threads share the daemon's cores.
void ActLoop(BenchClient& c, const std::string& path, const std::vector<std::string>& acts,
             const std::string& source, const Clock::time_point& end, std::vector<double>* ms) {
  const std::string want = "\"source\":\"" + source + "\"";
  for (size_t i = 0; Clock::now() < end; ++i) {
    const auto t0 = Clock::now();
    const HttpReply r = c.Post(path, acts[i % acts.size()]);
    const auto t1 = Clock::now();
    if (r.status != 200 || r.body.find(want) == std::string::npos) {
      throw std::runtime_error("act: HTTP " + std::to_string(r.status) + " " + r.body);
    }
    ms->push_back(Ms(t1 - t0));
  }
}

// `clients` threads, one keep-alive connection each, acting as fast as they can: each on a
// session of its own (one daemon worker each), or all on one shared session.
json ActConcurrent(const Options& o, int port, const ActLoad& load, int clients, bool shared) {
  const std::vector<Transition> data = PendulumTransitions(400, 0.01, load.seed);
  const std::vector<std::string> acts = ActBodies(data);
  const std::string body = TransitionsBody(data, 0, data.size());
  std::vector<std::string> ids;
  {
    BenchClient c("127.0.0.1", port);
    for (int i = 0; i < clients; ++i)
      ids.push_back(shared && i > 0 ? ids[0] : PreparedSession(c, load, body));
  }
  const double seconds = o.quick ? 0.5 : 3.0;
  std::vector<std::vector<double>> latencies(static_cast<size_t>(clients));
  std::vector<std::string> errors(static_cast<size_t>(clients));
  std::atomic<int> ready{0};
  std::atomic<bool> go{false};
  Clock::time_point start, end;
  std::vector<std::thread> threads;
  for (int k = 0; k < clients; ++k) {
    threads.emplace_back([&, k] {
      try {
        BenchClient c("127.0.0.1", port);
        const std::string path = "/v1/sessions/" + ids[static_cast<size_t>(k)] + "/act";
        for (size_t i = 0; i < 20; ++i) {
          const json j = Expect(c.Post(path, acts[i]), 200, "act");
          if (j["source"] != load.source) throw std::runtime_error("source " + j["source"].dump());
        }
        ++ready;
        while (!go) std::this_thread::yield();
        ActLoop(c, path, acts, load.source, end, &latencies[static_cast<size_t>(k)]);
      } catch (const std::exception& e) {
        errors[static_cast<size_t>(k)] = e.what();
        ++ready;
      }
    });
  }
  while (ready < clients) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  // Where the two cores went: the client threads' CPU and the daemon's, over the timed window.
  const std::string daemon = std::to_string(o.daemon_pid);
  const double load_avg = LoadAverage(), client0 = CpuSeconds("self");
  const double daemon0 = o.daemon_pid ? CpuSeconds(daemon) : -1;
  start = Clock::now();
  end = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  go = true;
  for (auto& t : threads) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  const double client_cpu = CpuSeconds("self") - client0;
  const double daemon_cpu = o.daemon_pid ? CpuSeconds(daemon) - daemon0 : -1;
  for (const std::string& e : errors) {
    if (!e.empty()) throw std::runtime_error("concurrent act: " + e);
  }
  std::vector<double> all;
  for (const auto& l : latencies) all.insert(all.end(), l.begin(), l.end());
  const Percentiles p = Summarise(all);
  const double timed = static_cast<double>(std::max<size_t>(p.count, 1));
  return {
      {"clients", clients},
      {"shared_session", shared},
      {"seconds", elapsed},
      {"acts_per_second", static_cast<double>(p.count) / elapsed},
      {"latency", ToJson(p)},
      {"load_average_1min", load_avg},
      {"client_cpu_us_per_act", client_cpu * 1e6 / timed},
      {"daemon_cpu_us_per_act", daemon_cpu < 0 ? json(nullptr) : json(daemon_cpu * 1e6 / timed)}};
}

// 8 clients planning, one session each (the API's pendulum example at population × horizon).
json ActConcurrentPlanner(const Options& o, int port, int population, int horizon) {
  SessionSpec spec;
  spec.population = population;
  spec.horizon = horizon;
  json r = ActConcurrent(o, port, ActLoad{PendulumSession(spec), "planner", 22}, 8, false);
  r.update({{"population", population}, {"horizon", horizon}});
  return r;
}

// A dyna session acting by its [64, 64] policy: one client against Session::Act in process,
// then 8 clients on one shared session and on a session each.
void PolicyScenarios(const Options& o, int port, json* results) {
  SessionSpec spec;
  spec.dyna = true;
  const ActLoad load{PendulumSession(spec), "policy", 26};
  json& r = *results;
  r["policy_act_1client"] = ActRoundTrips(port, load, o.quick ? 200 : 10000);
  r["policy_act_1client"]["agent"] = load.config["agent"];
  const json& one = r["policy_act_1client"];
  std::cout << "policy_act_1client: http p50 " << one["http"]["p50_ms"] << " ms, p99 "
            << one["http"]["p99_ms"] << " ms; in process p50 " << one["in_process"]["p50_ms"]
            << " ms" << std::endl;
  for (const bool shared : {true, false}) {
    const std::string key = shared ? "policy_act_8clients_shared" : "policy_act_8clients_own";
    r[key] = ActConcurrent(o, port, load, 8, shared);
    r[key]["agent"] = load.config["agent"];
    std::cout << key << ": " << r[key]["acts_per_second"] << " act/s, p50 "
              << r[key]["latency"]["p50_ms"] << " ms, p99 " << r[key]["latency"]["p99_ms"]
              << " ms, max " << r[key]["latency"]["max_ms"] << " ms; CPU per act: client "
              << r[key]["client_cpu_us_per_act"] << " µs, daemon "
              << r[key]["daemon_cpu_us_per_act"] << " µs (load " << r[key]["load_average_1min"]
              << ")" << std::endl;
  }
}

// Transitions pushed in batches of `batch` into one session (refit every 25, window 400).
json Ingest(const Options& o, int port, int batch, int64_t total) {
  if (o.quick) total = std::min<int64_t>(total, batch * int64_t{20});
  const int distinct = static_cast<int>(std::min<int64_t>(total, 20000));
  const std::vector<Transition> data = PendulumTransitions(distinct, 0.01, 23);
  std::vector<std::string> bodies;
  for (int b = 0; b + batch <= distinct; b += batch)
    bodies.push_back(TransitionsBody(data, static_cast<size_t>(b), static_cast<size_t>(batch)));
  BenchClient c("127.0.0.1", port);
  const std::string id = CreateSession(c, PendulumSession(SessionSpec{}));
  const std::string path = "/v1/sessions/" + id + "/transitions";
  const int64_t requests = total / batch;
  std::vector<double> ms;
  int64_t refits = 0;
  const auto start = Clock::now();
  for (int64_t r = 0; r < requests; ++r) {
    const auto t0 = Clock::now();
    const HttpReply reply = c.Post(path, bodies[static_cast<size_t>(r) % bodies.size()]);
    ms.push_back(Ms(Clock::now() - t0));
    if (reply.status != 200)
      throw std::runtime_error("ingest: HTTP " + std::to_string(reply.status) + " " + reply.body);
    if (reply.body.find("\"refit\":true") != std::string::npos) ++refits;
  }
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  return {{"batch", batch},
          {"transitions", requests * batch},
          {"seconds", elapsed},
          {"transitions_per_second", static_cast<double>(requests * batch) / elapsed},
          {"refits", refits},
          {"request", ToJson(Summarise(ms))},
          {"body_bytes", bodies[0].size()}};
}

// A manual refit of the whole buffer at 200,000 transitions.
json Refit(const Options& o, int port) {
  const int64_t n = o.quick ? 20000 : 200000;
  SessionSpec spec;
  spec.capacity = n;
  spec.every = 0;
  spec.window = 0;
  const std::vector<Transition> data = PendulumTransitions(static_cast<int>(n), 0.01, 24);
  BenchClient c("127.0.0.1", port);
  const std::string id = CreateSession(c, PendulumSession(spec));
  for (int64_t b = 0; b < n; b += 1000) {
    Expect(c.Post("/v1/sessions/" + id + "/transitions",
                  TransitionsBody(data, static_cast<size_t>(b), 1000)),
           200, "push");
  }
  std::vector<double> ms;
  json model;
  for (int i = 0; i < (o.quick ? 2 : 7); ++i) {
    const auto t0 = Clock::now();
    const HttpReply r = c.Post("/v1/sessions/" + id + "/refit", "{}");
    ms.push_back(Ms(Clock::now() - t0));
    model = Expect(r, 200, "refit")["model"];
  }
  return {{"transitions", n},
          {"samples", model["fit"]["samples"]},
          {"fit_seconds", model["fit"]["seconds"]},
          {"features", model["features"].size()},
          {"round_trip", ToJson(Summarise(ms))}};
}

// A fresh daemon with `sessions` sessions (the defaults: refit every 25 on a window of 400,
// history of 50 models) holding `per` transitions each.
json Memory(const Options& o, int sessions, int per) {
  if (o.quick) sessions = 50;
  Daemon d(o.daemon, o.threads);
  const long rss0 = d.Status("VmRSS");
  const std::vector<Transition> data = PendulumTransitions(per, 0.01, 25);
  std::vector<std::string> bodies;
  for (int b = 0; b < per; b += 1000)
    bodies.push_back(TransitionsBody(data, static_cast<size_t>(b),
                                     static_cast<size_t>(std::min(1000, per - b))));
  BenchClient c("127.0.0.1", d.port());
  const json config = PendulumSession(SessionSpec{});
  const auto start = Clock::now();
  for (int s = 0; s < sessions; ++s) {
    const std::string id = CreateSession(c, config);
    for (const std::string& body : bodies)
      Expect(c.Post("/v1/sessions/" + id + "/transitions", body), 200, "push");
  }
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  const long rss = d.Status("VmRSS"), hwm = d.Status("VmHWM");
  const double stored = static_cast<double>(sessions) * per;
  return {{"sessions", sessions},
          {"transitions_per_session", per},
          {"seconds", elapsed},
          {"rss_start_mib", rss0 / 1024.0},
          {"rss_mib", rss / 1024.0},
          {"hwm_mib", hwm / 1024.0},
          {"bytes_per_transition", (rss - rss0) * 1024.0 / stored},
          {"bytes_per_session", (rss - rss0) * 1024.0 / sessions}};
}

int Main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--daemon") {
      o.daemon = value();
    } else if (a == "--threads") {
      o.threads = std::stoi(value());
    } else if (a == "--out") {
      o.out = value();
    } else if (a == "--port") {
      o.port = std::stoi(value());
    } else if (a == "--quick") {
      o.quick = true;
    } else if (a == "--only") {
      std::stringstream ss(value());
      for (std::string s; std::getline(ss, s, ',');) o.only.insert(s);
    } else {
      std::cerr << "usage: sindyrl_bench_http [--daemon PATH] [--threads N] [--out FILE] [--quick] "
                   "[--only act,act_nn,concurrent,policy,ingest,refit,memory] [--port P]\n";
      return 2;
    }
  }
  json out = {{"daemon", o.daemon},
              {"load_average_1min_at_start", LoadAverage()},
              {"daemon_threads", o.threads},
              {"quick", o.quick},
              {"hardware_threads", std::thread::hardware_concurrency()}};
  json& r = out["results"];
  {
    std::unique_ptr<Daemon> own;
    if (o.port == 0) own = std::make_unique<Daemon>(o.daemon, o.threads);
    struct {
      int p;
      int port() const { return p; }
    } d{own ? own->port() : o.port};
    if (own) o.daemon_pid = own->pid();
    struct ActCase {
      int n, h;
      bool nn;
    };
    // The NN right after the SINDy session of the same size: the ratio from adjacent runs.
    for (const ActCase& a : {ActCase{500, 20, false}, ActCase{500, 20, true},
                             ActCase{100, 10, false}, ActCase{1000, 30, false}}) {
      const bool for_ratio = a.n == 500 && a.h == 20;
      if (!o.Run("act") && !(for_ratio && o.Run("act_nn"))) continue;
      const std::string key =
          "act_1client_" + std::to_string(a.n) + "x" + std::to_string(a.h) + (a.nn ? "_nn" : "");
      r[key] = ActSingle(o, d.port(), a.n, a.h, a.nn);
      std::cout << key << ": http p50 " << r[key]["http"]["p50_ms"] << " ms, p99 "
                << r[key]["http"]["p99_ms"] << " ms; in process p50 "
                << r[key]["in_process"]["p50_ms"] << " ms" << std::endl;
    }
    if (o.Run("concurrent")) {
      for (auto [n, h] : {std::pair{100, 10}, std::pair{500, 20}}) {
        const std::string key = "act_8clients_" + std::to_string(n) + "x" + std::to_string(h);
        r[key] = ActConcurrentPlanner(o, d.port(), n, h);
        std::cout << key << ": " << r[key]["acts_per_second"] << " act/s, p50 "
                  << r[key]["latency"]["p50_ms"] << " ms, p99 " << r[key]["latency"]["p99_ms"]
                  << " ms, max " << r[key]["latency"]["max_ms"] << " ms" << std::endl;
      }
    }
    if (o.Run("policy")) PolicyScenarios(o, d.port(), &r);
    if (o.Run("ingest")) {
      for (auto [b, total] : {std::pair{1, int64_t{10000}}, std::pair{1000, int64_t{400000}}}) {
        const std::string key = "ingest_batch" + std::to_string(b);
        r[key] = Ingest(o, d.port(), b, total);
        std::cout << key << ": " << r[key]["transitions_per_second"] << " transitions/s"
                  << std::endl;
      }
    }
    if (o.Run("refit")) {
      r["refit_200k"] = Refit(o, d.port());
      std::cout << "refit_200k: round trip p50 " << r["refit_200k"]["round_trip"]["p50_ms"] << " ms"
                << std::endl;
    }
  }
  if (o.Run("memory")) {
    r["memory"] = Memory(o, 1000, 10000);
    std::cout << "memory: " << r["memory"]["sessions"] << " sessions: " << r["memory"]["rss_mib"]
              << " MiB resident (peak " << r["memory"]["hwm_mib"] << ")" << std::endl;
  }
  if (!o.out.empty()) std::ofstream(o.out) << out.dump(2) << "\n";
  return 0;
}

}  // namespace
}  // namespace sindyrl::bench

int main(int argc, char** argv) {
  try {
    return sindyrl::bench::Main(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "sindyrl_bench_http: " << e.what() << "\n";
    return 1;
  }
}
