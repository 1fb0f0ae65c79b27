// Benchmarks of the policies learned in a model (dyna): one action of the [64, 64] network and
// of a sparse policy, the trainers' surrogate steps per second, and the CPU seconds each trainer
// needs to reach a return near the PyTorch reference's on Pendulum-v1 (the exact map as the
// surrogate, so the time is the trainer's, not a fitted model's).
//
//   sindyrl_bench_policy [--export DIR] [--ppo-budget STEPS] [--gradient-budget STEPS]
//                        [Google Benchmark flags]
//
// --export DIR writes what bench/peers/torch_policy.py runs on: the evaluation and training
// starts and policy_manifest.json (the target, the budgets, the settings).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench_problems.hpp"
#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "model/dynamics_model.hpp"
#include "planner/planner.hpp"
#include "policy/policy.hpp"
#include "policy/sparse_policy.hpp"

namespace sindyrl::bench {
namespace {

constexpr uint64_t kSeed = 1;
constexpr double kReference = -127.1;         // the PyTorch reference's mean-action return
constexpr double kTarget = kReference * 1.1;  // within 10 %
constexpr int kEvalStarts = 20, kTrainStarts = 4000, kEpisode = 200;
int64_t ppo_budget = 3000000, gradient_budget = 20000000;

// Pendulum-v1 (Gymnasium) as a discrete map on its observation (cos θ, sin θ, θ̇), as
// client/envs/gym_pendulum.cpp's GymPendulum steps it: the speed first, clipped to ±8, then the
// angle by the new speed, here a rotation of (cos θ, sin θ) so the map needs no atan2.
class GymPendulumMap final : public DynamicsModel {
 public:
  static constexpr double kA = 3.0 * 10.0 / 2.0, kB = 3.0, kDt = 0.05, kMaxSpeed = 8.0,
                          kMaxTorque = 2.0;

  std::string kind() const override { return "true"; }
  int state_dim() const override { return 3; }
  int action_dim() const override { return 1; }
  ModelTime time() const override { return ModelTime::kDiscrete; }

  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double, Eigen::MatrixXd* out,
                  ModelScratch*) const override {
    out->resize(x.rows(), 3);
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      const double c = x(i, 0), s = x(i, 1);
      const double w = Speed(s, x(i, 2), u(i, 0));
      const double rc = std::cos(w * kDt), rs = std::sin(w * kDt);
      (*out)(i, 0) = c * rc - s * rs;
      (*out)(i, 1) = s * rc + c * rs;
      (*out)(i, 2) = w;
    }
  }

  // Exact, for the gradient trainer: ∂w'/∂(s, θ̇, u) where the clips are inactive, and the
  // rotation's derivative (−s', c')·dt along w'.
  void Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double, Eigen::MatrixXd* a,
                Eigen::MatrixXd* b) const override {
    const double c = x(0), s = x(1);
    const double torque = std::clamp(u(0), -kMaxTorque, kMaxTorque);
    const double raw = x(2) + (kA * s + kB * torque) * kDt;
    const double w = std::clamp(raw, -kMaxSpeed, kMaxSpeed);
    const double rc = std::cos(w * kDt), rs = std::sin(w * kDt);
    const double c1 = c * rc - s * rs, s1 = s * rc + c * rs;
    const double free = std::abs(raw) < kMaxSpeed ? 1.0 : 0.0;
    const double u_free = std::abs(u(0)) < kMaxTorque ? 1.0 : 0.0;
    const Eigen::RowVector3d dw(0.0, free * kA * kDt, free);
    const double dw_du = free * u_free * kB * kDt;
    a->resize(3, 3);
    a->row(0) = Eigen::RowVector3d(rc, -rs, 0.0) - s1 * kDt * dw;
    a->row(1) = Eigen::RowVector3d(rs, rc, 0.0) + c1 * kDt * dw;
    a->row(2) = dw;
    b->resize(3, 1);
    (*b)(0, 0) = -s1 * kDt * dw_du;
    (*b)(1, 0) = c1 * kDt * dw_du;
    (*b)(2, 0) = dw_du;
  }

 private:
  // The new speed: Gymnasium clips the torque, then the speed.
  static double Speed(double s, double thdot, double u) {
    const double torque = std::clamp(u, -kMaxTorque, kMaxTorque);
    return std::clamp(thdot + (kA * s + kB * torque) * kDt, -kMaxSpeed, kMaxSpeed);
  }
};

// Gymnasium's reward as a cost: θ² (θ normalized to [−π, π)) + 0.1 θ̇² + 0.001 u².
ControlProblem GymProblem() {
  ControlProblem p;
  p.dt = GymPendulumMap::kDt;
  p.u_low = Eigen::VectorXd::Constant(1, -GymPendulumMap::kMaxTorque);
  p.u_high = Eigen::VectorXd::Constant(1, GymPendulumMap::kMaxTorque);
  p.angles = {AnglePair{0, 1}};
  CostTerm angle;
  angle.kind = CostTerm::Kind::kAngle;
  angle.index = 0;
  angle.sin_index = 1;
  angle.target = 0.0;
  angle.weight = 1.0;
  CostTerm speed;
  speed.kind = CostTerm::Kind::kState;
  speed.index = 2;
  speed.weight = 0.1;
  CostTerm effort;
  effort.kind = CostTerm::Kind::kAction;
  effort.index = 0;
  effort.weight = 0.001;
  p.cost = Cost({angle, speed, effort});
  return p;
}

// Pendulum-v1's reset: θ ~ U(−π, π), θ̇ ~ U(−1, 1), as observations.
Eigen::MatrixXd GymStarts(int n, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd x(n, 3);
  for (int i = 0; i < n; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI);
    x.row(i) << std::cos(th), std::sin(th), rng.Uniform(-1.0, 1.0);
  }
  return x;
}
const Eigen::MatrixXd& EvalStarts() {
  static const Eigen::MatrixXd x = GymStarts(kEvalStarts, 100);
  return x;
}
const Eigen::MatrixXd& TrainStarts() {
  static const Eigen::MatrixXd x = GymStarts(kTrainStarts, 200);
  return x;
}

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// ---- acting --------------------------------------------------------------------------------

// The default policy ([64, 64] tanh) with a filter, as a trained one looks to act.
Policy ActPolicy() {
  Rng rng(kSeed);
  PolicyOptions o;
  o.output_scale = 1.0;
  Policy p(3, Eigen::VectorXd::Constant(1, -2.0), Eigen::VectorXd::Constant(1, 2.0), o, &rng);
  p.SetObservationFilter(Eigen::RowVector3d(0.0, 0.0, 0.5), Eigen::RowVector3d(0.7, 0.7, 2.0));
  return p;
}

// States cycled through, so the branch predictor does not learn one.
constexpr int kActStates = 1024;

enum class ActPath { kInto, kVector, kOneRowBatch, kFreshBatch };

void PolicyAct(benchmark::State& state, ActPath path) {
  const Policy policy = ActPolicy();
  const Eigen::MatrixXd x = GymStarts(kActStates, 7);
  std::vector<Eigen::VectorXd> rows;
  for (int i = 0; i < kActStates; ++i) rows.emplace_back(x.row(i).transpose());
  PolicyScratch scratch;
  PolicyWorkspace ws;
  Eigen::MatrixXd one(1, 3), u;
  double out[1];
  int i = 0;
  for (auto _ : state) {
    const Eigen::VectorXd& s = rows[static_cast<size_t>(i)];
    switch (path) {
      case ActPath::kInto:
        policy.ActInto(s.data(), out, &scratch);
        benchmark::DoNotOptimize(out[0]);
        break;
      case ActPath::kVector:
        benchmark::DoNotOptimize(policy.Act(s));
        break;
      case ActPath::kOneRowBatch:
        one = s.transpose();
        policy.Act(one, &u, &ws);
        benchmark::DoNotOptimize(u.data());
        break;
      case ActPath::kFreshBatch: {  // what Act(VectorXd) did before ActInto
        PolicyWorkspace fresh;
        Eigen::MatrixXd uu;
        policy.Act(Eigen::MatrixXd(s.transpose()), &uu, &fresh);
        benchmark::DoNotOptimize(uu.data());
        break;
      }
    }
    benchmark::ClobberMemory();
    i = (i + 1) % kActStates;
  }
}

// A sparse policy of 16 terms of the degree-3 library of the observation (20 features), the
// size a distillation keeps (max_terms 25).
SparsePolicy ActSparsePolicy() {
  LibraryOptions lib;
  lib.polynomial_degree = 3;
  FeatureLibrary library(lib, {"cos_th", "sin_th", "thdot"});
  Rng rng(kSeed);
  Eigen::MatrixXd xi = Eigen::MatrixXd::Zero(1, library.size());
  for (int f = 0; f < library.size(); ++f) {
    if (f % 5 != 4) xi(0, f) = rng.Uniform(-1.0, 1.0);
  }
  return SparsePolicy(std::move(library), xi, Eigen::VectorXd::Constant(1, -2.0),
                      Eigen::VectorXd::Constant(1, 2.0));
}

void SparseAct(benchmark::State& state) {
  const SparsePolicy policy = ActSparsePolicy();
  const Eigen::MatrixXd x = GymStarts(kActStates, 7);
  std::vector<Eigen::VectorXd> rows;
  for (int i = 0; i < kActStates; ++i) rows.emplace_back(x.row(i).transpose());
  int i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(policy.Act(rows[static_cast<size_t>(i)]));
    i = (i + 1) % kActStates;
  }
  state.counters["terms"] = static_cast<double>(policy.nonzero());
}

// ---- training ------------------------------------------------------------------------------

PolicyTrainerOptions TrainerOptions(PolicyTrainerOptions::Kind kind) {
  PolicyTrainerOptions o;  // the defaults: sindy-rl's PPO, the gradient trainer's 50 × 64
  o.kind = kind;
  o.seed = kSeed;
  o.rollout_length = kEpisode;
  return o;
}

std::unique_ptr<PolicyTrainer> MakeTrainer(PolicyTrainerOptions::Kind kind) {
  const ControlProblem p = GymProblem();
  return MakePolicyTrainer(TrainerOptions(kind), 3, p.u_low, p.u_high);
}

// One Train call per iteration (a PPO iteration of 4,000 steps, or one gradient update of
// 64 × 50), warm: the trainer continues where the last left.
void TrainerSteps(benchmark::State& state, PolicyTrainerOptions::Kind kind) {
  const GymPendulumMap model;
  const ControlProblem problem = GymProblem();
  auto trainer = MakeTrainer(kind);
  Rng rng(kSeed + 1);
  int64_t steps = 0;
  for (auto _ : state) {
    steps += trainer->Train(model, problem, TrainStarts(), 1, &rng).surrogate_steps;
  }
  state.counters["steps/s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}

// Trains from scratch in chunks, evaluating the mean action after each (not timed) on the 20
// starts, until the return reaches kTarget or the budget is spent. The benchmark's time is the
// training's CPU time.
void TrainerToTarget(benchmark::State& state, PolicyTrainerOptions::Kind kind) {
  const GymPendulumMap model;
  const ControlProblem problem = GymProblem();
  const bool ppo = kind == PolicyTrainerOptions::Kind::kPpo;
  const int64_t budget = ppo ? ppo_budget : gradient_budget;
  // Every PPO iteration; every 5 gradient updates (16,000 steps).
  const int64_t chunk = ppo ? 4000 : 5 * 64 * 50;
  double cpu = 0, last = -INFINITY, best = -INFINITY;
  int64_t steps = 0;
  bool reached = false;
  for (auto _ : state) {
    auto trainer = MakeTrainer(kind);
    Rng rng(kSeed + 1);
    while (steps < budget && !reached) {
      const double t0 = ThreadCpuSeconds();
      steps += trainer->Train(model, problem, TrainStarts(), chunk, &rng).surrogate_steps;
      cpu += ThreadCpuSeconds() - t0;
      state.PauseTiming();
      last = EvaluatePolicy(trainer->policy(), model, problem, Integrator::kEuler, EvalStarts(),
                            kEpisode);
      best = std::max(best, last);
      reached = last >= kTarget;
      state.ResumeTiming();
    }
  }
  state.counters["cpu_seconds"] = cpu;
  state.counters["steps"] = static_cast<double>(steps);
  state.counters["reached"] = reached ? 1 : 0;
  state.counters["return"] = last;
  state.counters["best_return"] = best;
  state.counters["target"] = kTarget;
  state.counters["budget"] = static_cast<double>(budget);
}

void RegisterAll() {
  using benchmark::RegisterBenchmark;
  using Kind = PolicyTrainerOptions::Kind;
  RegisterBenchmark("policy/act/64x64/into", PolicyAct, ActPath::kInto)
      ->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("policy/act/64x64/vector", PolicyAct, ActPath::kVector)
      ->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("policy/act/64x64/one_row_batch", PolicyAct, ActPath::kOneRowBatch)
      ->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("policy/act/64x64/fresh_batch", PolicyAct, ActPath::kFreshBatch)
      ->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("sparse/act/pendulum", SparseAct)->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("trainer/ppo/steps", TrainerSteps, Kind::kPpo)->Unit(benchmark::kMillisecond);
  RegisterBenchmark("trainer/gradient/steps", TrainerSteps, Kind::kGradient)
      ->Unit(benchmark::kMillisecond);
  RegisterBenchmark("trainer/ppo/to_target", TrainerToTarget, Kind::kPpo)
      ->Iterations(1)
      ->Unit(benchmark::kSecond);
  RegisterBenchmark("trainer/gradient/to_target", TrainerToTarget, Kind::kGradient)
      ->Iterations(1)
      ->Unit(benchmark::kSecond);
}

void Export(const std::string& dir) {
  std::filesystem::create_directories(dir);
  WriteMatrix(dir + "/policy_eval_starts.f64", EvalStarts());
  WriteMatrix(dir + "/policy_train_starts.f64", TrainStarts());
  const PolicyTrainerOptions o = TrainerOptions(PolicyTrainerOptions::Kind::kPpo);
  const PpoOptions& p = o.ppo;
  nlohmann::json m = {{"eval_starts", dir + "/policy_eval_starts.f64"},
                      {"train_starts", dir + "/policy_train_starts.f64"},
                      {"episode", kEpisode},
                      {"reference", kReference},
                      {"target", kTarget},
                      {"ppo_budget", ppo_budget},
                      {"gradient_budget", gradient_budget},
                      {"hidden", o.policy.hidden},
                      {"output_scale", o.policy.output_scale},
                      {"ppo",
                       {{"learning_rate", p.learning_rate},
                        {"gamma", p.gamma},
                        {"lambda", p.lambda},
                        {"clip", p.clip},
                        {"batch", p.batch},
                        {"minibatch", p.minibatch},
                        {"epochs", p.epochs},
                        {"value_clip", p.value_clip},
                        {"grad_clip", p.grad_clip},
                        {"value_coef", p.value_coef},
                        {"value_hidden", p.value_hidden},
                        {"normalize_observations", p.normalize_observations},
                        {"scale_rewards", p.scale_rewards}}}};
  std::ofstream(dir + "/policy_manifest.json") << m.dump(2) << "\n";
}

}  // namespace
}  // namespace sindyrl::bench

int main(int argc, char** argv) {
  std::vector<char*> args;
  std::string export_dir;
  for (int i = 0; i < argc; ++i) {
    const auto flag = [&](const char* name) {
      return std::strcmp(argv[i], name) == 0 && i + 1 < argc;
    };
    if (flag("--export")) {
      export_dir = argv[++i];
    } else if (flag("--ppo-budget")) {
      sindyrl::bench::ppo_budget = std::stoll(argv[++i]);
    } else if (flag("--gradient-budget")) {
      sindyrl::bench::gradient_budget = std::stoll(argv[++i]);
    } else {
      args.push_back(argv[i]);
    }
  }
  sindyrl::SetRolloutThreads(1);
  if (!export_dir.empty()) sindyrl::bench::Export(export_dir);
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  if (benchmark::ReportUnrecognizedArguments(n, args.data())) return 1;
  sindyrl::bench::RegisterAll();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
