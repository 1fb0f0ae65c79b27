// In-process benchmarks of the core: STLSQ fits (exact, and from sufficient statistics),
// planners on the pendulum, oscillator and NN models, the bare rollout kernel, and how act and
// refit costs grow with population, horizon, features and window.
//
//   sindyrl_bench [--export DIR] [Google Benchmark flags]
//   sindyrl_bench --isa [Google Benchmark flags]   only the per-ISA rollouts and plans (run once
//                                                  per SINDYRL_KERNEL value by scripts/bench.sh)
//
// --export DIR writes the data the NumPy peers run on (bench/peers/numpy_peers.py) with our
// results on it (Ξ of every fit case; the costs of one fixed set of pendulum sequences), and
// a manifest.json describing them.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench_problems.hpp"
#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "model/sparse_model.hpp"
#include "nn/dense_kernel.hpp"
#include "nn/kernel_isa.hpp"
#include "optimizer/gram_stlsq.hpp"
#include "optimizer/stlsq.hpp"
#include "planner/planner.hpp"
#include "planner/rollout_internal.hpp"
#include "replay/replay_buffer.hpp"
#include "replay/window_stats.hpp"

namespace sindyrl::bench {
namespace {

struct FitSize {
  int rows, features;
};
constexpr FitSize kFitSizes[] = {{400, 8}, {2000, 15}, {20000, 20}, {200000, 20}};
struct PlanSize {
  int population, horizon;
};
constexpr PlanSize kPlanSizes[] = {{500, 20}, {1000, 30}, {4000, 30}};
constexpr uint64_t kSeed = 1;

const FitCase& CachedFit(int rows, int features) {
  static std::map<std::pair<int, int>, FitCase> cache;
  auto it = cache.find({rows, features});
  if (it == cache.end())
    it = cache.emplace(std::pair{rows, features}, MakeFitCase(rows, features)).first;
  return it->second;
}

constexpr int kEnsembleMembers = 20;

const PlanCase& CachedPlan(const std::string& name) {
  static std::map<std::string, PlanCase> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    PlanCase c = name == "pendulum"            ? PendulumCase()
                 : name == "oscillator"        ? OscillatorCase()
                 : name == "oscillator-nn"     ? OscillatorNnCase()
                 : name == "pendulum-ensemble" ? EnsemblePendulumCase(kEnsembleMembers)
                 : name == "pendulum-member"   ? EnsembleMemberCase(kEnsembleMembers)
                 : name == "cartpole-mm"       ? CartpoleMassMatrixCase()
                                               : PendulumNnCase();
    it = cache.emplace(name, std::move(c)).first;
  }
  return it->second;
}

// ---- fits ----------------------------------------------------------------------------------

void FitExact(benchmark::State& state, int rows, int features) {
  const FitCase& c = CachedFit(rows, features);
  for (auto _ : state) benchmark::DoNotOptimize(FitStlsq(c.theta, c.y, c.options));
  state.counters["rows/s"] =
      benchmark::Counter(static_cast<double>(rows), benchmark::Counter::kIsIterationInvariantRate);
}

// Statistics built from the data, the rule checked, then the Gram solve: a fit from scratch.
void FitGramFromData(benchmark::State& state, int rows, int features) {
  const FitCase& c = CachedFit(rows, features);
  bool gram = true;
  for (auto _ : state) {
    const GramStats s = GramStats::FromData(c.theta, c.y);
    std::optional<FitResult> r = TryFitStlsqGram(s, c.options);
    if (!r) {
      gram = false;
      r = FitStlsq(c.theta, c.y, c.options);
    }
    benchmark::DoNotOptimize(r);
  }
  state.counters["gram_path"] = gram ? 1 : 0;
  state.counters["rows/s"] =
      benchmark::Counter(static_cast<double>(rows), benchmark::Counter::kIsIterationInvariantRate);
}

// The rule and the solve only: a refit when the session keeps the statistics.
void FitGramSolve(benchmark::State& state, int rows, int features) {
  const FitCase& c = CachedFit(rows, features);
  const GramStats s = GramStats::FromData(c.theta, c.y);
  state.counters["condition"] = ScaledCondition(s.gram);
  state.counters["gram_path"] = GramPathApplies(s, 0.0, 1.0) ? 1 : 0;
  for (auto _ : state) benchmark::DoNotOptimize(TryFitStlsqGram(s, c.options));
}

// ---- planners ------------------------------------------------------------------------------

void SetPlanCounters(benchmark::State& state, const PlanCase& c, double evals_per_plan) {
  state.counters["evals/s"] =
      benchmark::Counter(evals_per_plan, benchmark::Counter::kIsIterationInvariantRate);
  if (c.flops_per_eval > 0) {
    state.counters["GFLOP/s"] = benchmark::Counter(evals_per_plan * c.flops_per_eval * 1e-9,
                                                   benchmark::Counter::kIsIterationInvariantRate);
  }
}

void PlanWith(benchmark::State& state, const std::string& model, PlannerOptions o) {
  const PlanCase& c = CachedPlan(model);
  o.seed = kSeed;
  std::unique_ptr<Planner> planner = MakePlanner(o);
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(planner->Plan(*c.model, c.problem, c.x0, t));
    t += c.problem.dt;
  }
  const double passes = o.kind == PlannerOptions::Kind::kCem ? o.cem.iterations : 1;
  const double copies =
      o.uncertainty == Uncertainty::kTsInf ? std::min(o.particles, c.model->ensemble_size()) : 1;
  SetPlanCounters(state, c, passes * copies * o.population * (o.horizon - 1));
  state.SetLabel(nn::KernelIsaName(nn::ActiveKernelIsa()));
}

void Plan(benchmark::State& state, const std::string& model, PlannerOptions::Kind kind,
          int population, int horizon) {
  PlannerOptions o;
  o.kind = kind;
  o.population = population;
  o.horizon = horizon;
  PlanWith(state, model, o);
}

// The ensemble under PETS's tsinf: `particles` particles per candidate, particle p through
// member p mod M (20 members, 20 particles: 20 × the rows of one model).
void PlanTsInf(benchmark::State& state, int particles, int population, int horizon) {
  PlannerOptions o;
  o.population = population;
  o.horizon = horizon;
  o.uncertainty = Uncertainty::kTsInf;
  o.particles = particles;
  PlanWith(state, "pendulum-ensemble", o);
}

// The same with the daemon's default: the second core's helper once an evaluation has enough
// row-steps (planner/rollout.cpp).
void PlanTwoThreads(benchmark::State& state, const std::string& model, PlannerOptions::Kind kind,
                    int population, int horizon) {
  SetRolloutThreads(0);
  Plan(state, model, kind, population, horizon);
  SetRolloutThreads(1);
}

void PlanTwoThreadsTsInf(benchmark::State& state, int particles, int population, int horizon) {
  SetRolloutThreads(0);
  PlanTsInf(state, particles, population, horizon);
  SetRolloutThreads(1);
}

// Fixed random-shooting sequences (an Rng's, step-major, then row, action): the rollout
// benchmarks' and the NumPy peer's input.
std::vector<Eigen::MatrixXd> DrawSequences(const ControlProblem& p, int population, int horizon,
                                           uint64_t seed) {
  Rng rng(seed);
  std::vector<Eigen::MatrixXd> actions(static_cast<size_t>(horizon));
  for (auto& a : actions) {
    a.resize(population, p.u_low.size());
    for (Eigen::Index i = 0; i < population; ++i) {
      for (Eigen::Index j = 0; j < p.u_low.size(); ++j)
        a(i, j) = rng.Uniform(p.u_low(j), p.u_high(j));
    }
  }
  return actions;
}

// The rollout kernel alone (model, Euler step, projection, cost) on fixed sequences.
void Rollout(benchmark::State& state, const std::string& model, int population, int horizon) {
  const PlanCase& c = CachedPlan(model);
  const std::vector<Eigen::MatrixXd> actions = DrawSequences(c.problem, population, horizon, kSeed);
  Eigen::VectorXd costs;
  RolloutWorkspace ws;
  for (auto _ : state) {
    EvaluateSequences(*c.model, c.problem, c.x0, 0.0, actions, &costs, &ws);
    benchmark::DoNotOptimize(costs.data());
  }
  SetPlanCounters(state, c, static_cast<double>(population) * (horizon - 1));
  state.SetLabel(nn::KernelIsaName(nn::ActiveKernelIsa()));
}

// One path forced: the fused kernel against the generic path through Derivative, same rows.
void RolloutOn(benchmark::State& state, const std::string& model, int population, int horizon,
               RolloutPath path, Integrator integrator) {
  const PlanCase& c = CachedPlan(model);
  const ActionTape tape = [&] {
    ActionTape t;
    t.Resize(population, horizon, static_cast<int>(c.problem.u_low.size()));
    DrawUniform({kSeed, 0, 0, DrawPurpose::kUniformAction}, c.problem, &t, nn::KernelIsa::kBaseline,
                1);
    return t;
  }();
  RolloutOptions o;
  o.path = path;
  o.integrator = integrator;
  o.threads = 1;
  RolloutBatch batch;
  batch.members = {kAggregateMember};
  Eigen::MatrixXd costs;
  RolloutWorkspace ws;
  for (auto _ : state) {
    EvaluateBatch(*c.model, c.problem, c.x0, 0.0, ViewOf(tape), batch, o, &costs, &ws);
    benchmark::DoNotOptimize(costs.data());
  }
  SetPlanCounters(state, c, static_cast<double>(population) * (horizon - 1));
  state.SetLabel(path == RolloutPath::kGeneric ? "generic"
                                               : nn::KernelIsaName(nn::ActiveKernelIsa()));
}

// The model evaluation alone (Θ(x, u)·Ξᵀ on a batch), the part the flop count describes.
void ModelEval(benchmark::State& state, const std::string& model, int population) {
  const PlanCase& c = CachedPlan(model);
  Rng rng(3);
  Eigen::MatrixXd x(population, c.x0.size()), u(population, 1), xdot;
  for (Eigen::Index i = 0; i < x.size(); ++i) x(i) = rng.Uniform(-1, 1);
  for (Eigen::Index i = 0; i < u.size(); ++i) u(i) = rng.Uniform(-4, 4);
  ModelScratch scratch;
  for (auto _ : state) {
    c.model->Derivative(x, u, 0.0, &xdot, &scratch);
    benchmark::DoNotOptimize(xdot.data());
  }
  SetPlanCounters(state, c, population);
}

// The same on a given NN kernel path (the active one restored after).
void ModelEvalOn(benchmark::State& state, const std::string& model, int population,
                 nn::KernelIsa isa) {
  const nn::KernelIsa saved = nn::ActiveKernelIsa();
  if (!nn::SetActiveKernelIsa(isa)) {
    state.SkipWithError("kernel path not available");
    return;
  }
  ModelEval(state, model, population);
  nn::SetActiveKernelIsa(saved);
}

void PlanOn(benchmark::State& state, const std::string& model, PlannerOptions::Kind kind,
            int population, int horizon, nn::KernelIsa isa) {
  const nn::KernelIsa saved = nn::ActiveKernelIsa();
  if (!nn::SetActiveKernelIsa(isa)) {
    state.SkipWithError("kernel path not available");
    return;
  }
  Plan(state, model, kind, population, horizon);
  nn::SetActiveKernelIsa(saved);
}

// ---- scaling -------------------------------------------------------------------------------

// The pendulum with a degree-d library: 5, 15, 35, 70 features, the true terms where present.
std::shared_ptr<const SparseModel> PendulumOfDegree(int degree) {
  LibraryOptions lib;
  lib.polynomial_degree = degree;
  FeatureLibrary library(lib, {"cos_th", "sin_th", "thdot", "u"});
  const std::vector<std::string> names = library.names();
  Eigen::MatrixXd coef = Eigen::MatrixXd::Zero(3, library.size());
  const auto set = [&](int row, const std::string& name, double v) {
    for (size_t j = 0; j < names.size(); ++j)
      if (names[j] == name) coef(row, static_cast<Eigen::Index>(j)) = v;
  };
  set(0, "sin_th thdot", -1.0);
  set(1, "cos_th thdot", 1.0);
  set(2, "sin_th", -9.81);
  set(2, "thdot", -0.1);
  set(2, "u", 1.0);
  FitResult fit;
  fit.coefficients = coef;
  fit.support = (coef.array() != 0.0).matrix();
  fit.rmse = Eigen::VectorXd::Zero(3);
  return std::make_shared<const SparseModel>(ModelKind::kSindy, std::move(library), 3, 1,
                                             std::move(fit));
}

void PlanFeatures(benchmark::State& state, int degree) {
  const PlanCase& c = CachedPlan("pendulum");
  const auto model = PendulumOfDegree(degree);
  PlannerOptions o;
  o.population = 1000;
  o.horizon = 30;
  std::unique_ptr<Planner> planner = MakePlanner(o);
  for (auto _ : state) benchmark::DoNotOptimize(planner->Plan(*model, c.problem, c.x0, 0.0));
  state.counters["features"] = model->library().size();
  state.counters["evals/s"] =
      benchmark::Counter(1000.0 * 29, benchmark::Counter::kIsIterationInvariantRate);
}

// A session's refit work at window W on noisy pendulum data (degree 2, 15 features), after 25
// new transitions: the exact path re-reads the window (copy, Θ, QR/COD STLSQ); the statistics
// path retires and admits the 25 rows, then solves p × p.
struct RefitFixture {
  explicit RefitFixture(int64_t window)
      : library(Degree2(), {"cos_th", "sin_th", "thdot", "u"}),
        buffer(3, 1, window),
        stats(FitRows{&library, DerivativeTarget::kForward, 0.05, {}, {}}, 3, window, window),
        stream(PendulumTransitions(static_cast<int>(window) + 5000, 0.01, 5)) {
    options.threshold = 0.05;
    options.alpha = 1e-4;
    for (int64_t i = 0; i < window; ++i) Push(1);
  }
  static LibraryOptions Degree2() {
    LibraryOptions lib;
    lib.polynomial_degree = 2;
    return lib;
  }
  void Push(int n) {
    stats.Retire(buffer, n);
    for (int i = 0; i < n; ++i) buffer.Push(stream[next++ % stream.size()]);
    stats.Admit(buffer, n);
  }
  FeatureLibrary library;
  ReplayBuffer buffer;
  WindowStats stats;
  std::vector<Transition> stream;
  size_t next = 0;
  StlsqOptions options;
};

void RefitExact(benchmark::State& state, int64_t window) {
  RefitFixture f(window);
  Eigen::MatrixXd theta;
  for (auto _ : state) {
    const TransitionBatch b = f.buffer.Recent(window);
    f.library.Evaluate(b.x, b.u, &theta);
    benchmark::DoNotOptimize(FitStlsq(theta, (b.x_next - b.x) / 0.05, f.options));
  }
  state.counters["window"] = static_cast<double>(window);
}

void RefitGram(benchmark::State& state, int64_t window) {
  RefitFixture f(window);
  int64_t gram = 0, refits = 0;
  const int64_t rebuilds = f.stats.rebuilds();
  for (auto _ : state) {
    f.Push(25);
    std::optional<FitResult> r = TryFitStlsqGram(f.stats.stats(), f.options, f.stats.drift());
    ++refits;
    if (r) {
      ++gram;
    } else {  // what the session does when the rule says no
      const TransitionBatch b = f.buffer.Recent(window);
      Eigen::MatrixXd theta;
      f.library.Evaluate(b.x, b.u, &theta);
      r = FitStlsq(theta, (b.x_next - b.x) / 0.05, f.options);
    }
    benchmark::DoNotOptimize(r);
  }
  state.counters["window"] = static_cast<double>(window);
  state.counters["gram_fraction"] = static_cast<double>(gram) / static_cast<double>(refits);
  state.counters["rebuilds/iter"] = benchmark::Counter(
      static_cast<double>(f.stats.rebuilds() - rebuilds), benchmark::Counter::kAvgIterations);
}

// Ingest cost per transition with the statistics kept (Retire/Push/Admit), batches of b.
void IngestStats(benchmark::State& state, int batch) {
  RefitFixture f(400);
  for (auto _ : state) f.Push(batch);
  state.counters["transitions/s"] =
      benchmark::Counter(batch, benchmark::Counter::kIsIterationInvariantRate);
}

// ---- the scalar libm calls the rollout must keep (bit-identical results) -------------------

enum class Op { kAtan2, kHypot, kMultiply };

// 1,000 calls on values in [−1, 1], as the cost and the projection make them per step.
void Libm(benchmark::State& state, Op op) {
  Rng rng(6);
  std::vector<double> a(1000), b(1000), out(1000);
  for (size_t i = 0; i < a.size(); ++i) {
    a[i] = rng.Uniform(-1, 1);
    b[i] = rng.Uniform(-1, 1);
  }
  for (auto _ : state) {
    switch (op) {
      case Op::kAtan2:
        for (size_t i = 0; i < a.size(); ++i) out[i] = std::atan2(a[i], b[i]);
        break;
      case Op::kHypot:
        for (size_t i = 0; i < a.size(); ++i) out[i] = std::hypot(a[i], b[i]);
        break;
      case Op::kMultiply:
        for (size_t i = 0; i < a.size(); ++i) out[i] = a[i] * b[i];
        break;
    }
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
}

// ---- the core's clock ----------------------------------------------------------------------

// A chain of dependent integer adds retires one per cycle: iterations/s is the clock rate.
void ClockProbe(benchmark::State& state) {
  constexpr int64_t kAdds = 100000000;
  for (auto _ : state) {
    uint64_t x = 0;
    for (int64_t i = 0; i < kAdds; ++i) asm volatile("add $1, %0" : "+r"(x));
    benchmark::DoNotOptimize(x);
  }
  state.counters["GHz"] =
      benchmark::Counter(kAdds * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}

// ---- registration --------------------------------------------------------------------------

std::string Size(int a, int b) { return std::to_string(a) + "x" + std::to_string(b); }

// The rollout kernel and planners once more, for scripts/bench.sh's per-ISA runs (one process per
// SINDYRL_KERNEL value; the label says which path ran: one the CPU lacks falls back).
void RegisterIsa() {
  using benchmark::RegisterBenchmark;
  using Kind = PlannerOptions::Kind;
  for (const char* model : {"pendulum", "oscillator"}) {
    const std::string n = std::string(model) + "/1000x30";
    RegisterBenchmark(("isa/rollout/" + n).c_str(), Rollout, model, 1000, 30)
        ->Unit(benchmark::kMicrosecond);
    RegisterBenchmark(("isa/plan/rs/" + n).c_str(), Plan, model, Kind::kRandomShooting, 1000, 30)
        ->Unit(benchmark::kMicrosecond);
    RegisterBenchmark(("isa/plan/cem/" + n).c_str(), Plan, model, Kind::kCem, 1000, 30)
        ->Unit(benchmark::kMicrosecond);
  }
}

void RegisterAll() {
  using benchmark::RegisterBenchmark;
  using Kind = PlannerOptions::Kind;
  RegisterBenchmark("clock/probe", ClockProbe)->Iterations(5);
  RegisterBenchmark("libm/atan2/1000", Libm, Op::kAtan2)->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("libm/hypot/1000", Libm, Op::kHypot)->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("libm/multiply/1000", Libm, Op::kMultiply)->Unit(benchmark::kMicrosecond);
  for (const FitSize& s : kFitSizes) {
    const std::string n = Size(s.rows, s.features);
    RegisterBenchmark(("fit/exact/" + n).c_str(), FitExact, s.rows, s.features)
        ->Unit(benchmark::kMillisecond);
    RegisterBenchmark(("fit/gram_from_data/" + n).c_str(), FitGramFromData, s.rows, s.features)
        ->Unit(benchmark::kMillisecond);
    RegisterBenchmark(("fit/gram_solve/" + n).c_str(), FitGramSolve, s.rows, s.features)
        ->Unit(benchmark::kMicrosecond);
  }
  for (const char* model : {"pendulum", "oscillator"}) {
    for (const PlanSize& s : kPlanSizes) {
      const std::string n = std::string(model) + "/" + Size(s.population, s.horizon);
      RegisterBenchmark(("plan/rs/" + n).c_str(), Plan, model, Kind::kRandomShooting, s.population,
                        s.horizon)
          ->Unit(benchmark::kMillisecond);
      RegisterBenchmark(("plan/cem/" + n).c_str(), Plan, model, Kind::kCem, s.population, s.horizon)
          ->Unit(benchmark::kMillisecond);
      RegisterBenchmark(("rollout/" + n).c_str(), Rollout, model, s.population, s.horizon)
          ->Unit(benchmark::kMillisecond);
    }
    RegisterBenchmark(("model/" + std::string(model) + "/1000").c_str(), ModelEval, model, 1000)
        ->Unit(benchmark::kMicrosecond);
  }
  // Two threads where they pay (the default in the daemon): wall time, so they are comparable.
  for (const PlanSize& s : kPlanSizes) {
    const std::string n = "pendulum/" + Size(s.population, s.horizon);
    RegisterBenchmark(("plan2t/rs/" + n).c_str(), PlanTwoThreads, "pendulum", Kind::kRandomShooting,
                      s.population, s.horizon)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    RegisterBenchmark(("plan2t/cem/" + n).c_str(), PlanTwoThreads, "pendulum", Kind::kCem,
                      s.population, s.horizon)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
  }
  // The ensemble target: 20 members, tsinf with 20 particles, against one member alone.
  // The mass-matrix form in the kernel (Cramer per lane) against its generic path (LU per row).
  for (const auto& [name, integrator] :
       {std::pair{"euler", Integrator::kEuler}, std::pair{"rk4", Integrator::kRk4}}) {
    for (const auto& [path_name, path] :
         {std::pair{"kernel", RolloutPath::kKernel}, std::pair{"generic", RolloutPath::kGeneric}}) {
      RegisterBenchmark(
          ("rollout/cartpole-mm/1000x30/" + std::string(name) + "/" + path_name).c_str(), RolloutOn,
          "cartpole-mm", 1000, 30, path, integrator)
          ->Unit(benchmark::kMicrosecond);
    }
  }
  RegisterBenchmark("plan/rs/pendulum-ensemble/tsinf20/1000x30", PlanTsInf, 20, 1000, 30)
      ->Unit(benchmark::kMillisecond);
  RegisterBenchmark("plan/rs/pendulum-member/1000x30", Plan, "pendulum-member",
                    Kind::kRandomShooting, 1000, 30)
      ->Unit(benchmark::kMillisecond);
  RegisterBenchmark("plan2t/rs/pendulum-ensemble/tsinf20/1000x30", PlanTwoThreadsTsInf, 20, 1000,
                    30)
      ->UseRealTime()
      ->Unit(benchmark::kMillisecond);
  RegisterBenchmark("plan2t/rs/pendulum-nn/500x20", PlanTwoThreads, "pendulum-nn",
                    Kind::kRandomShooting, 500, 20)
      ->UseRealTime()
      ->Unit(benchmark::kMillisecond);
  RegisterBenchmark("plan/rs/pendulum-nn/500x20", Plan, "pendulum-nn", Kind::kRandomShooting, 500,
                    20)
      ->Unit(benchmark::kMillisecond);
  RegisterBenchmark("plan/cem/pendulum-nn/500x20", Plan, "pendulum-nn", Kind::kCem, 500, 20)
      ->Unit(benchmark::kMillisecond);
  RegisterBenchmark("rollout/pendulum-nn/500x20", Rollout, "pendulum-nn", 500, 20)
      ->Unit(benchmark::kMillisecond);
  RegisterBenchmark("model/pendulum-nn/1000", ModelEval, "pendulum-nn", 1000)
      ->Unit(benchmark::kMicrosecond);
  // The NN on the oscillator, against plan/rs/oscillator/500x20 (a SINDy model without libm
  // calls in its rollout: the hardest comparison for the NN).
  RegisterBenchmark("plan/rs/oscillator-nn/500x20", Plan, "oscillator-nn", Kind::kRandomShooting,
                    500, 20)
      ->Unit(benchmark::kMillisecond);
  RegisterBenchmark("plan2t/rs/oscillator-nn/500x20", PlanTwoThreads, "oscillator-nn",
                    Kind::kRandomShooting, 500, 20)
      ->UseRealTime()
      ->Unit(benchmark::kMillisecond);
  // The NN model's float32 kernel on the baseline x86-64 path (what a CPU without AVX2 runs).
  RegisterBenchmark("model/pendulum-nn/1000/baseline", ModelEvalOn, "pendulum-nn", 1000,
                    nn::KernelIsa::kBaseline)
      ->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("plan/rs/pendulum-nn/500x20/baseline", PlanOn, "pendulum-nn",
                    Kind::kRandomShooting, 500, 20, nn::KernelIsa::kBaseline)
      ->Unit(benchmark::kMillisecond);

  for (int n : {100, 250, 500, 1000, 2000, 4000, 8000}) {
    RegisterBenchmark(("scale/population/pendulum/" + Size(n, 30)).c_str(), Plan, "pendulum",
                      Kind::kRandomShooting, n, 30)
        ->Unit(benchmark::kMillisecond);
  }
  for (int h : {5, 10, 20, 30, 60, 120}) {
    RegisterBenchmark(("scale/horizon/pendulum/" + Size(1000, h)).c_str(), Plan, "pendulum",
                      Kind::kRandomShooting, 1000, h)
        ->Unit(benchmark::kMillisecond);
  }
  for (int d : {1, 2, 3, 4}) {
    RegisterBenchmark(("scale/features/pendulum/degree" + std::to_string(d)).c_str(), PlanFeatures,
                      d)
        ->Unit(benchmark::kMillisecond);
  }
  for (int64_t w : {400, 2000, 20000, 200000}) {
    RegisterBenchmark(("scale/refit_exact/" + std::to_string(w)).c_str(), RefitExact, w)
        ->Unit(benchmark::kMicrosecond);
    RegisterBenchmark(("scale/refit_stats/" + std::to_string(w)).c_str(), RefitGram, w)
        ->Unit(benchmark::kMicrosecond);
  }
  for (int b : {1, 25, 1000}) {
    RegisterBenchmark(("ingest/stats/batch" + std::to_string(b)).c_str(), IngestStats, b)
        ->Unit(benchmark::kMicrosecond);
  }
}

// ---- export for the peers ------------------------------------------------------------------

void Export(const std::string& dir) {
  std::filesystem::create_directories(dir);
  nlohmann::json manifest;
  for (const FitSize& s : kFitSizes) {
    const FitCase& c = CachedFit(s.rows, s.features);
    const std::string base = dir + "/fit_" + c.name;
    WriteMatrix(base + "_theta.f64", c.theta);
    WriteMatrix(base + "_y.f64", c.y);
    WriteMatrix(base + "_xi_exact.f64", FitStlsq(c.theta, c.y, c.options).coefficients);
    const GramStats stats = GramStats::FromData(c.theta, c.y);
    const std::optional<FitResult> gram = TryFitStlsqGram(stats, c.options);
    if (gram) WriteMatrix(base + "_xi_gram.f64", gram->coefficients);
    manifest["fits"].push_back({{"name", c.name},
                                {"rows", s.rows},
                                {"features", s.features},
                                {"theta", base + "_theta.f64"},
                                {"y", base + "_y.f64"},
                                {"xi_exact", base + "_xi_exact.f64"},
                                {"xi_gram", gram ? base + "_xi_gram.f64" : ""},
                                {"condition", ScaledCondition(stats.gram)},
                                {"threshold", c.options.threshold},
                                {"alpha", c.options.alpha},
                                {"max_iter", c.options.max_iter},
                                {"normalize_columns", c.options.normalize_columns},
                                {"unbias", c.options.unbias}});
  }
  // The pendulum planner: its Ξ, problem, and one set of sequences with our costs.
  const PlanCase& p = CachedPlan("pendulum");
  const auto& model = static_cast<const SparseModel&>(*p.model);
  WriteMatrix(dir + "/plan_pendulum_xi.f64", model.coefficients());
  const int n = 1000, h = 30;
  const std::vector<Eigen::MatrixXd> actions = DrawSequences(p.problem, n, h, kSeed);
  Eigen::MatrixXd a(h, n);
  for (int k = 0; k < h; ++k) a.row(k) = actions[static_cast<size_t>(k)].col(0).transpose();
  Eigen::VectorXd costs;
  RolloutWorkspace ws;
  EvaluateSequences(model, p.problem, p.x0, 0.0, actions, &costs, &ws);
  WriteMatrix(dir + "/plan_pendulum_actions.f64", a);
  WriteMatrix(dir + "/plan_pendulum_costs.f64", costs);
  nlohmann::json sizes = nlohmann::json::array();
  for (const PlanSize& s : kPlanSizes) sizes.push_back({s.population, s.horizon});
  manifest["plan"] = {
      {"model", "pendulum"},
      {"degree", 2},
      {"xi", dir + "/plan_pendulum_xi.f64"},
      {"x0", {p.x0(0), p.x0(1), p.x0(2)}},
      {"dt", p.problem.dt},
      {"u_low", p.problem.u_low(0)},
      {"u_high", p.problem.u_high(0)},
      {"cost",
       {{"angle_target", M_PI}, {"angle_weight", 1.0}, {"thdot_weight", 0.1}, {"u_weight", 0.001}}},
      {"sizes", sizes},
      {"check",
       {{"population", n},
        {"horizon", h},
        {"actions", dir + "/plan_pendulum_actions.f64"},
        {"costs", dir + "/plan_pendulum_costs.f64"}}}};
  std::ofstream(dir + "/manifest.json") << manifest.dump(2) << "\n";
}

}  // namespace
}  // namespace sindyrl::bench

int main(int argc, char** argv) {
  std::vector<char*> args;
  std::string export_dir;
  bool isa = false;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--isa") == 0) {
      isa = true;
    } else if (std::strcmp(argv[i], "--export") == 0 && i + 1 < argc) {
      export_dir = argv[++i];
    } else if (std::strncmp(argv[i], "--export=", 9) == 0) {
      export_dir = argv[i] + 9;
    } else {
      args.push_back(argv[i]);
    }
  }
  // Single-threaded unless a benchmark says otherwise (the targets are single-threaded).
  sindyrl::SetRolloutThreads(1);
  if (!export_dir.empty()) sindyrl::bench::Export(export_dir);
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  if (benchmark::ReportUnrecognizedArguments(n, args.data())) return 1;
  if (isa) {
    sindyrl::bench::RegisterIsa();
  } else {
    sindyrl::bench::RegisterAll();
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
