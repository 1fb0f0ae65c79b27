#include "paper/paper.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "http_client.hpp"
#include "mechanics/mechanics.hpp"
#include "names.hpp"
#include "paper/figures.hpp"
#include "paper/gradient.hpp"
#include "paper/lqr_balance.hpp"
#include "paper/mechanics.hpp"
#include "paper/report.hpp"
#include "paper/schedule.hpp"
#include "progress.hpp"

namespace sindyrl {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Pendulum-v1 learning curves: episodes 1–10 (2,000 environment steps), one session.
constexpr int kLearningEpisodes = 10;
// Cart-pole: three episodes (1,200 steps) cover the target's first 1,000 environment steps.
constexpr int kCartpoleEpisodes = 3;
constexpr int kDynaEpisodes = 5;
// The planners the gradient and mass-matrix rows name.
constexpr auto kIlqr = PlannerOptions::Kind::kIlqr;
constexpr auto kCem = PlannerOptions::Kind::kCem;

Experiment E(std::string id, std::string env, std::string agent, double noise, std::string title,
             int episodes = 1, std::optional<PlannerOptions::Kind> planner = std::nullopt) {
  Experiment e;
  e.id = std::move(id);
  e.env = std::move(env);
  e.agent = std::move(agent);
  e.noise = noise;
  e.title = std::move(title);
  e.episodes = episodes;
  e.planner = planner;
  return e;
}

// The coefficient additions' settings (docs/experiments.md, "Recovered parameters").
Experiment Midpoint(Experiment e) {
  return e.With("model.derivative", "midpoint").With("model.library.angle_identities", "reduce");
}

// Coefficients of a map are per step: the threshold scales with dt (0.05 on ẋ is 0.0025 on
// x_next at dt = 0.05).
Experiment Discrete(Experiment e) {
  return e.With("model.derivative", "discrete")
      .With("model.library.angle_identities", "reduce")
      .With("model.optimizer.threshold", 0.0025);
}

Experiment Ensemble(Experiment e, const std::string& mode) {
  e = e.With("model.ensemble", {{"n_models", 20}});
  if (mode != "aggregate") e = e.With("planner.uncertainty", {{"mode", mode}, {"particles", 20}});
  return e;
}

// planner.uncertainty's modes, and each one's part of a row id ("mean_std" → "mean-std").
constexpr const char* kModes[] = {"aggregate", "tsinf", "ts1", "mean_std"};
std::string IdPart(const std::string& mode) { return mode == "mean_std" ? "mean-std" : mode; }

// E-SINDy on the noisy online pendulum under each mode; the aggregate row is
// "pendulum-ensemble".
std::vector<Experiment> OnlineEnsembleRows() {
  std::vector<Experiment> out;
  for (const std::string mode : kModes) {
    const std::string id =
        mode == "aggregate" ? "pendulum-ensemble" : "pendulum-ensemble-" + IdPart(mode);
    out.push_back(Ensemble(Midpoint(E(id, names::kPendulum, names::kSindy, 0.01,
                                      "E-SINDy online, midpoint, reduce, " + mode)),
                           mode));
  }
  return out;
}

// Forgetting inside the oscillator's 100-transition window; chosen on seeds 10–14.
constexpr double kOscillatorHalfLife = 10;
constexpr double kLinearHalfLife = 4;

// The offline short-data pendulum under each uncertainty mode: forward and midpoint, 50 and
// 100 clean transitions, an ensemble of 20.
std::vector<Experiment> UncertaintyRows() {
  std::vector<Experiment> out;
  for (const char* target : {"forward", "midpoint"}) {
    for (const int n : {50, 100}) {
      for (const char* mode : kModes) {
        const std::string id =
            std::string("pendulum-offline") + std::to_string(n) + "-" + target + "-" + IdPart(mode);
        Experiment e = E(id, names::kPendulum, names::kSindyOffline, 0.0,
                         std::string("E-SINDy offline, ") + std::to_string(n) + " transitions, " +
                             target + ", " + mode)
                           .Offline(n)
                           .With("model.derivative", target)
                           .With("model.library.angle_identities", "reduce");
        out.push_back(Ensemble(e, mode));
      }
    }
  }
  return out;
}

// The experiments, a list per section of the report.

// The study's own: the pendulum swing-up and the drifting oscillator, every agent.
std::vector<Experiment> StudyRows() {
  return {
      E("pendulum-sindy", names::kPendulum, names::kSindy, 0.01, "SINDy-RL online"),
      E("pendulum-sindy-offline", names::kPendulum, names::kSindyOffline, 0.0, "SINDy offline"),
      E("oscillator-sindy", names::kOscillator, names::kSindy, 0.0, "SINDy-RL online"),
      E("oscillator-nn", names::kOscillator, names::kNn, 0.0, "NN model"),
      E("oscillator-dqn", names::kOscillator, names::kDqn, 0.0, "DQN (state), online"),
      E("oscillator-dqn-ref", names::kOscillator, names::kDqnRef, 0.0,
        "DQN (state + reference), online"),
      E("oscillator-dqn-ref-trained", names::kOscillator, names::kDqnRefTrained, 0.0,
        "DQN (state + reference), trained 5 episodes first, scored greedy"),
      E("oscillator-ls", names::kOscillator, names::kLs, 0.0, "LS (ridge α = 1e-4)"),
      E("oscillator-oracle", names::kOscillator, names::kOracle, 0.0,
        "oracle (true model; spec ≈ 0.010)"),
      E("oscillator-zero", names::kOscillator, names::kZero, 0.0, "zero action (spec 0.50)"),
  };
}

// Beyond the study: the coefficient additions on the study's pendulum.
std::vector<Experiment> PendulumCoefficientRows() {
  return {
      Midpoint(E("pendulum-sindy-midpoint", names::kPendulum, names::kSindy, 0.01,
                 "SINDy-RL online, midpoint, reduce")),
      Midpoint(E("pendulum-sindy-midpoint-clean", names::kPendulum, names::kSindy, 0.0,
                 "SINDy-RL online, clean observations, midpoint, reduce")),
      Discrete(E("pendulum-sindy-discrete", names::kPendulum, names::kSindy, 0.01,
                 "SINDy-RL online, discrete map, reduce")),
      Midpoint(E("pendulum-sindy-offline-midpoint", names::kPendulum, names::kSindyOffline, 0.0,
                 "SINDy offline, midpoint, reduce")),
      Discrete(E("pendulum-sindy-offline-discrete", names::kPendulum, names::kSindyOffline, 0.0,
                 "SINDy offline, discrete map, reduce")),
  };
}

// The coefficient additions on the oscillator, and forgetting.
std::vector<Experiment> OscillatorCoefficientRows() {
  return {
      E("oscillator-sindy-midpoint", names::kOscillator, names::kSindy, 0.0,
        "SINDy-RL online, midpoint")
          .With("model.derivative", "midpoint"),
      E("oscillator-sindy-forget", names::kOscillator, names::kSindy, 0.0,
        "SINDy-RL online, midpoint, half-life 10")
          .With("model.derivative", "midpoint")
          .With("refit.half_life", kOscillatorHalfLife),
      // The oscillator is linear: with the degree-1 library the short effective window of
      // forgetting has no quadratic terms to lend the stiffness to (half-life chosen on
      // seeds 10–14 among 3, 4, 5, 7).
      E("oscillator-sindy-linear", names::kOscillator, names::kSindy, 0.0,
        "SINDy-RL online, midpoint, degree-1 library")
          .With("model.derivative", "midpoint")
          .With("model.library.polynomial_degree", 1),
      E("oscillator-sindy-linear-forget", names::kOscillator, names::kSindy, 0.0,
        "SINDy-RL online, midpoint, degree-1 library, half-life 4")
          .With("model.derivative", "midpoint")
          .With("model.library.polynomial_degree", 1)
          .With("refit.half_life", kLinearHalfLife),
      E("oscillator-sindy-discrete", names::kOscillator, names::kSindy, 0.0,
        "SINDy-RL online, discrete map")
          .With("model.derivative", "discrete")
          .With("model.optimizer.threshold", 0.0025),
  };
}

// Beyond the study: learning across episodes on Gymnasium's Pendulum-v1, and PILCO's
// cart-pole swing-up (docs/experiments.md).
std::vector<Experiment> BeyondRows() {
  return {
      E("gym-pendulum-sindy-rs", names::kGymPendulum, names::kSindy, 0.0,
        "SINDy-RL, random shooting", kLearningEpisodes, PlannerOptions::Kind::kRandomShooting),
      E("gym-pendulum-sindy-cem", names::kGymPendulum, names::kSindy, 0.0, "SINDy-RL, CEM",
        kLearningEpisodes, PlannerOptions::Kind::kCem),
      E("gym-pendulum-nn", names::kGymPendulum, names::kNn, 0.0, "NN model", kLearningEpisodes),
      E("gym-pendulum-dqn", names::kGymPendulum, names::kDqn, 0.0, "DQN", kLearningEpisodes),
      E("gym-pendulum-oracle", names::kGymPendulum, names::kOracle, 0.0, "oracle (true model, CEM)",
        kLearningEpisodes),
      E("cartpole-sindy", names::kCartpole, names::kSindy, 0.0, "SINDy-RL", kCartpoleEpisodes),
      // Midpoint targets with RK4 rollouts, and an ensemble of 20 on them (chosen on seeds
      // 100–109, docs/experiments.md; ts1 there was worse at 40× the time, so it has no row).
      E("cartpole-sindy-midpoint", names::kCartpole, names::kSindy, 0.0,
        "SINDy-RL, midpoint, RK4 rollouts", kCartpoleEpisodes)
          .With("model.derivative", "midpoint")
          .With("planner.integrator", "rk4"),
      Ensemble(E("cartpole-ensemble", names::kCartpole, names::kSindy, 0.0,
                 "E-SINDy (20), midpoint, RK4, aggregate", kCartpoleEpisodes)
                   .With("model.derivative", "midpoint")
                   .With("planner.integrator", "rk4"),
               "aggregate"),
      E("cartpole-oracle", names::kCartpole, names::kOracle, 0.0,
        "oracle (true model, same planner)"),
      E("cartpole-zero", names::kCartpole, names::kZero, 0.0, "zero action"),
  };
}

// Gradient-based planning: iLQR (each environment's settings, client/envs/) beside the
// rows above that sample, and the oracle with each planner (docs/experiments.md).
std::vector<Experiment> GradientRows() {
  return {
      E("pendulum-sindy-ilqr", names::kPendulum, names::kSindy, 0.01, "SINDy-RL online, iLQR", 1,
        kIlqr),
      E("pendulum-oracle-ilqr", names::kPendulum, names::kOracle, 0.0, "oracle, iLQR", 1, kIlqr),
      E("gym-pendulum-sindy-ilqr", names::kGymPendulum, names::kSindy, 0.0, "SINDy-RL, iLQR",
        kLearningEpisodes, kIlqr),
      E("gym-pendulum-oracle-ilqr", names::kGymPendulum, names::kOracle, 0.0,
        "oracle (true model, iLQR)", kLearningEpisodes, kIlqr),
      E("cartpole-sindy-ilqr", names::kCartpole, names::kSindy, 0.0, "SINDy-RL, iLQR",
        kCartpoleEpisodes, kIlqr),
      E("cartpole-oracle-ilqr", names::kCartpole, names::kOracle, 0.0, "oracle (true model, iLQR)",
        1, kIlqr),
      E("cdp-oracle-ilqr", names::kCartDoublePendulum, names::kOracle, 0.0,
        "oracle (true model), iLQR", 1, kIlqr),
      E("cdp-oracle-cem", names::kCartDoublePendulum, names::kOracle, 0.0,
        "oracle (true model), CEM", 1, kCem),
      E("cdp-sindy-ilqr", names::kCartDoublePendulum, names::kSindy, 0.0,
        "SINDy-RL (degree 2), iLQR", 1, kIlqr),
  };
}

// Mass-matrix models (docs/experiments.md): the learned mechanics in the loop.
std::vector<Experiment> MassMatrixRows() {
  const auto mass_matrix = [](Experiment e) {
    return e.With("model.form", ModelFormName(ModelForm::kMassMatrix))
        .With("model.derivative", "midpoint");
  };
  return {
      mass_matrix(E("cartpole-sindy-mass-matrix", names::kCartpole, names::kSindy, 0.0,
                    "SINDy-RL, mass-matrix form, midpoint", kCartpoleEpisodes)),
      // Two iterations per act (chosen on seeds 100–102: 3/3 swing up and hold within three
      // episodes, one iteration 2/3): the learned model's plans need the second.
      mass_matrix(E("cdp-sindy-mass-matrix-ilqr", names::kCartDoublePendulum, names::kSindy, 0.0,
                    "SINDy-RL, mass-matrix form, midpoint, iLQR 40 × 2", kCartpoleEpisodes, kIlqr))
          .With("planner.ilqr.iterations", 2),
  };
}

// Policies learned in the model (docs/experiments.md): dyna with each trainer, the policy
// guiding CEM, the policy alone on the cart-pole and on the drifting oscillator.
std::vector<Experiment> DynaRows() {
  return {
      // Five episodes: the target is set at 1,000 real steps.
      E("gym-pendulum-dyna", names::kGymPendulum, names::kDyna, 0.0, "dyna, PPO, the policy acts",
        kDynaEpisodes),
      E("gym-pendulum-dyna-gradient", names::kGymPendulum, names::kDyna, 0.0,
        "dyna, model gradients, the policy acts", kDynaEpisodes)
          .With("agent.policy.trainer", "gradient"),
      E("gym-pendulum-dyna-guided", names::kGymPendulum, names::kDynaGuided, 0.0,
        "dyna, PPO, the policy guides CEM", kDynaEpisodes, PlannerOptions::Kind::kCem),
      // Five episodes: the target is set at 2,000 real steps.
      E("cartpole-dyna", names::kCartpole, names::kDyna, 0.0,
        "dyna, PPO in the mass-matrix model, the policy acts", kDynaEpisodes),
      E("oscillator-dyna", names::kOscillator, names::kDyna, 0.0, "dyna, PPO, the policy acts"),
  };
}

// Every experiment, in the report's order (results.json's, --only's).
std::vector<Experiment> AllExperiments() {
  std::vector<Experiment> ex;
  for (const auto section :
       {StudyRows, PendulumCoefficientRows, OnlineEnsembleRows, OscillatorCoefficientRows,
        UncertaintyRows, BeyondRows, GradientRows, MassMatrixRows, DynaRows}) {
    const std::vector<Experiment> rows = section();
    ex.insert(ex.end(), rows.begin(), rows.end());
  }
  return ex;
}

}  // namespace

Experiment Experiment::With(const std::string& path, json value) const {
  Experiment e = *this;
  e.overrides.emplace_back(path, std::move(value));
  return e;
}

Experiment Experiment::Offline(int transitions) const {
  Experiment e = *this;
  e.offline = transitions;
  return e;
}

json Experiment::Setting(const std::string& path) const {
  json out;
  for (const auto& [p, v] : overrides) {
    if (p == path) out = v;
  }
  return out;
}

const std::vector<Experiment>& Experiments() {
  static const std::vector<Experiment> experiments = AllExperiments();
  return experiments;
}

namespace {

// Marks the experiments `names` name (ids or 'prefix*'); throws for a name that names none.
void MarkExperiments(const std::vector<std::string>& names, bool value, std::vector<bool>* marks) {
  const auto& ex = Experiments();
  for (const std::string& name : names) {
    const bool prefix = !name.empty() && name.back() == '*';
    const std::string stem = prefix ? name.substr(0, name.size() - 1) : name;
    bool found = false;
    for (size_t i = 0; i < ex.size(); ++i) {
      if (prefix ? ex[i].id.rfind(stem, 0) == 0 : ex[i].id == name) {
        (*marks)[i] = value;
        found = true;
      }
    }
    if (!found) {
      std::string known;
      for (const Experiment& e : ex) known += (known.empty() ? "" : ", ") + e.id;
      throw std::invalid_argument("no experiment '" + name + "'; the experiments are " + known);
    }
  }
}

}  // namespace

std::vector<int> SelectExperiments(const std::vector<std::string>& only,
                                   const std::vector<std::string>& skip) {
  std::vector<bool> chosen(Experiments().size(), only.empty());
  MarkExperiments(only, true, &chosen);
  MarkExperiments(skip, false, &chosen);
  std::vector<int> out;
  for (size_t i = 0; i < chosen.size(); ++i) {
    if (chosen[i]) out.push_back(static_cast<int>(i));
  }
  return out;
}

int RunPaper(const PaperOptions& options, std::ostream& out) {
  if (options.seeds < 1) throw std::invalid_argument("--seeds must be at least 1");
  const int jobs_at_once = options.jobs > 0
                               ? options.jobs
                               : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const fs::path root = options.out;
  std::error_code ec;
  fs::create_directories(root / "runs", ec);
  if (ec) {
    throw std::runtime_error("cannot create '" + (root / "runs").string() + "': " + ec.message());
  }
  const auto started = std::chrono::steady_clock::now();

  json daemon = nullptr;
  {
    HttpClient http(options.server);
    daemon = http.Get("/v1/version");
  }

  ProgressBoard board(stderr, options.live_progress);
  std::vector<Job> jobs = PlanJobs(options);
  RunJobs(options, root, jobs_at_once, &board, &jobs);
  // The LQR balance beside the gradient rows: a few API calls and a simulation per seed.
  std::vector<LqrBalance> lqr;
  if (HasGradientRows(jobs)) {
    for (int s = 0; s < options.seeds; ++s) {
      lqr.push_back(RunLqrBalance(options.server, static_cast<uint64_t>(s)));
    }
  }
  // The mechanical systems' fits beside their rows: a few API calls and simulations each.
  std::vector<MechanicsFit> fits;
  for (const MechanicsFitOptions& o : MechanicsFitPlan(jobs, options.seeds)) {
    fits.push_back(RunMechanicsFit(options.server, o));
  }

  std::vector<std::string> warnings;
  std::vector<Figure> figures;
  try {
    figures = MakeFigures(root, jobs, &warnings);
  } catch (const std::exception& err) {
    warnings.push_back(std::string("figures: ") + err.what());
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  nlohmann::ordered_json results = ResultsJson(options, jobs, daemon, seconds);
  if (!lqr.empty()) {
    json balance = json::array();
    for (const LqrBalance& r : lqr) balance.push_back(LqrBalanceJson(r));
    results["lqr_balance"] = nlohmann::ordered_json::parse(balance.dump());
  }
  if (!fits.empty()) {
    json all = json::array();
    for (const MechanicsFit& f : fits) all.push_back(MechanicsFitJson(f));
    results["mechanics_fits"] = nlohmann::ordered_json::parse(all.dump());
  }
  WriteFile(root / "results.json", results.dump(2) + "\n");
  WriteFile(root / "report.md",
            Report(options, jobs, figures, daemon, warnings, seconds, lqr, fits));
  for (const auto& w : warnings) board.Log("warning: " + w);

  int failed = 0;
  for (const Job& j : jobs) failed += j.result ? 0 : 1;
  out << "report: " << (root / "report.md").string() << "\n";
  if (failed) {
    out << failed << " of " << jobs.size() << " runs failed (see the report's Problems)\n";
  }
  return failed;
}

}  // namespace sindyrl
