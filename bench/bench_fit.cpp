// A mechanical system's refit, the mass-matrix form (model.form mass_matrix) beside the
// explicit degree-3 form on the same 2,000 transitions, as docs/experiments.md's mass-matrix
// section fits them: random states, uniform forces, one RK4 step of the simulator each,
// midpoint targets, STLSQ at that section's thresholds, refit.window 2,000.
//
//   sindyrl_bench_fit [Google Benchmark flags]
//
// Each benchmark runs two sessions on the same data in turn, so their ratio comes from the same
// minutes of a shared machine: explicit degree 3, whose refit of its configured window is a
// solve from its running statistics, against either the mass-matrix form's refit of its
// configured window (from the statistics of its distinct columns) or, as "rows", the
// mass-matrix fit from the window's rows (a window other than the configured one: what every
// mass-matrix refit did before the statistics). Each iteration first slides the windows by 25
// new transitions, so the statistics add and evict rows; the counters are per-thread CPU
// milliseconds per call. The two mass-matrix paths are not run in one loop: the rows path's
// large temporaries make the allocator fault pages back in for whatever runs next.

#include <benchmark/benchmark.h>

#include <ctime>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "agents.hpp"
#include "codec/session_config_codec.hpp"
#include "core/random.hpp"
#include "envs.hpp"
#include "session/session.hpp"

namespace sindyrl::bench {
namespace {

using nlohmann::json;

constexpr int64_t kWindow = 2000;
constexpr int kSlide = 25;

double ThreadSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// client/paper/mechanics_fit.cpp's fit distribution: the cart within ±1 m, every angle anywhere.
std::vector<Transition> RandomTransitions(const Environment& env, int n, uint64_t seed) {
  Rng rng(seed);
  std::vector<Transition> out;
  const bool cartpole = env.name() == "cartpole";
  for (int i = 0; i < n; ++i) {
    Eigen::VectorXd x(env.state_dim());
    if (cartpole) {
      x << rng.Uniform(-1, 1), rng.Uniform(-1.5, 1.5), rng.Uniform(-M_PI, M_PI), rng.Uniform(-5, 5);
    } else {
      x << rng.Uniform(-1, 1), rng.Uniform(-1.5, 1.5), rng.Uniform(-M_PI, M_PI),
          rng.Uniform(-M_PI, M_PI), rng.Uniform(-4, 4), rng.Uniform(-4, 4);
    }
    const double u = env.Clip(rng.Uniform(env.u_low(), env.u_high()));
    Transition t;
    t.x = env.Observe(x);
    t.u = Eigen::VectorXd::Constant(1, u);
    t.x_next = env.Observe(env.Step(x, u, 0.0));
    t.t = i * env.dt();
    out.push_back(std::move(t));
  }
  return out;
}

SessionConfig Config(const Environment& env, bool mass_matrix, int64_t window) {
  json body = env.SessionProblem();
  json model = {
      {"kind", "sindy"},
      {"derivative", "midpoint"},
      {"optimizer", {{"threshold", env.name() == "cartpole" ? 0.08 : 0.05}, {"alpha", 1e-5}}}};
  if (mass_matrix) {
    model["form"] = "mass_matrix";
  } else {
    model["library"] = {{"polynomial_degree", 3}};
  }
  body["model"] = model;
  body["refit"] = {{"every", 0}, {"window", window}, {"min_samples", 1}};
  body["buffer"] = {{"capacity", kWindow}};
  CompleteSessionBody(env, &body);
  return ParseSessionConfig(body, ConfigSource::kRequest);
}

struct Timed {
  double ingest = 0, refit = 0;  // CPU seconds, summed over iterations
};

void Slide(Session* s, const std::vector<Transition>& stream, size_t* next, Timed* t) {
  std::vector<Transition> batch;
  for (int i = 0; i < kSlide; ++i) batch.push_back(stream[(*next)++ % stream.size()]);
  const double start = ThreadSeconds();
  s->AddTransitions(batch, std::vector<bool>(batch.size(), true));
  t->ingest += ThreadSeconds() - start;
}

void Refit(Session* s, std::optional<int64_t> window, Timed* t) {
  const double start = ThreadSeconds();
  benchmark::DoNotOptimize(s->Refit(window));
  t->refit += ThreadSeconds() - start;
}

// mass_window: the mass-matrix session's configured refit window; its refit is of kWindow.
void MechanicalRefit(benchmark::State& state, const std::string& name, int64_t mass_window) {
  const auto env = MakeEnvironment(name);
  const std::vector<Transition> stream = RandomTransitions(*env, 4 * kWindow, 11);
  Session explicit3("explicit3", Config(*env, false, kWindow), 0.0);
  Session mass("mass", Config(*env, true, mass_window), 0.0);
  const std::vector<Transition> first(stream.begin(), stream.begin() + kWindow);
  for (Session* s : {&explicit3, &mass}) {
    s->AddTransitions(first, std::vector<bool>(first.size(), true));
  }
  size_t next = kWindow;
  Timed te, tm;
  for (auto _ : state) {
    const size_t at = next;
    Slide(&explicit3, stream, &next, &te);
    next = at;
    Slide(&mass, stream, &next, &tm);
    Refit(&explicit3, std::nullopt, &te);
    Refit(&mass, kWindow, &tm);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["explicit3_ms"] = 1e3 * te.refit / n;
  state.counters["mass_matrix_ms"] = 1e3 * tm.refit / n;
  state.counters["ratio"] = tm.refit / te.refit;
  state.counters["ingest25_explicit3_ms"] = 1e3 * te.ingest / n;
  state.counters["ingest25_mass_matrix_ms"] = 1e3 * tm.ingest / n;
  state.counters["features_explicit3"] = explicit3.config().library_features();
  state.counters["row_columns_mass_matrix"] = mass.config().library_features();
}

}  // namespace
}  // namespace sindyrl::bench

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  using sindyrl::bench::kWindow;
  for (const char* name : {"cartpole", "cart-double-pendulum"}) {
    const std::string base = std::string("refit/mechanical/") + name;
    benchmark::RegisterBenchmark(base.c_str(), sindyrl::bench::MechanicalRefit, std::string(name),
                                 kWindow)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((base + "/rows").c_str(), sindyrl::bench::MechanicalRefit,
                                 std::string(name), kWindow / 2)
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
