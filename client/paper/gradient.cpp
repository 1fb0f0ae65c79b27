#include "paper/gradient.hpp"

#include <cmath>

#include "agents.hpp"
#include "envs.hpp"
#include "names.hpp"
#include "paper/beyond.hpp"
#include "paper/stats.hpp"

namespace sindyrl {

namespace {

constexpr const char* kEnvs[] = {names::kPendulum, names::kGymPendulum, names::kCartpole,
                                 names::kCartDoublePendulum};

bool IsGradientRow(const Experiment& e) {
  return e.planner == PlannerOptions::Kind::kIlqr || e.env == names::kCartDoublePendulum;
}

// "ilqr 40 × 3" / "cem 300 × 30 × 10": the planner a row ran with.
std::string PlannerCell(const Experiment& e) {
  const auto env = MakeEnvironment(e.env);
  const PlannerOptions p = AgentPlannerOptions(*env, e.planner, 0);
  std::string out = std::string(PlannerKindName(p.kind)) + " " + PlannerKindOf(p.kind).describe(p);
  if (p.integrator == Integrator::kRk4) out += ", RK4";
  return out;
}

// What the row achieved, as the environment's target reads it.
std::string ResultCell(const std::string& env, const std::vector<const Job*>& runs) {
  int n = 0, up = 0;
  std::vector<double> returns, from, pilco;
  for (const Job* j : runs) {
    if (!j->result) continue;
    ++n;
    const RunResult& r = *j->result;
    if (env == names::kGymPendulum) {
      returns.push_back(r.episodes.size() >= 2 ? MeanReturn(r, 2, 5) : MeanReturn(r, 1, 1));
      continue;
    }
    const int64_t steps = StepsUntilUpright(r);
    if (steps >= 0) {
      ++up;
      from.push_back(static_cast<double>(steps));
    }
    const auto& s = r.episodes.back().summary;
    if (s.contains("pilco_cost") && s["pilco_cost"].is_number()) {
      pilco.push_back(s["pilco_cost"].get<double>());
    }
  }
  if (!n) return "—";
  if (env == names::kGymPendulum) {
    const Stats s = Summarize(returns);
    return "return, ep. 2–5 (or ep. 1): " + Fixed(s.mean, 1) + " ± " + Fixed(s.std, 1);
  }
  std::string out = std::to_string(up) + " of " + std::to_string(n) + " up and staying up";
  if (!from.empty()) {
    const Stats s = Summarize(from);
    out += ", from environment step " + Fixed(s.mean, 0) + " on average";
  }
  if (!pilco.empty()) out += "; PILCO's cost " + Fixed(Summarize(pilco).mean, 3);
  return out;
}

// Wall time of a run over its environment steps (simulation, HTTP and planning; the paper's
// other runs share the machine).
std::string MsPerStep(const std::vector<const Job*>& runs) {
  const std::vector<double> ms = MsPerEnvStep(runs);
  return ms.empty() ? "—" : Fixed(Summarize(ms).mean, 2);
}

// (runs whose last episode succeeded, runs that finished) of an experiment; (0, 0) when it did
// not run.
std::pair<int, int> Successes(const std::vector<Job>& jobs, const std::string& id) {
  int ok = 0, n = 0;
  const int k = ExperimentIndex(id);
  for (const Job* j : k >= 0 ? JobsOf(jobs, k) : std::vector<const Job*>{}) {
    if (!j->result) continue;
    ++n;
    ok += j->result->episodes.back().summary.value("success", false);
  }
  return {ok, n};
}

void Targets(const std::vector<Job>& jobs, const std::vector<LqrBalance>& lqr, std::ostream& md) {
  md << "\nTargets (seeds 0–4; the iLQR settings were chosen on seeds 100–104):\n\n";
  if (const int k = ExperimentIndex("gym-pendulum-sindy-ilqr");
      k >= 0 && !JobsOf(jobs, k).empty()) {
    std::vector<double> later;
    for (const Job* j : JobsOf(jobs, k)) {
      if (j->result && j->result->episodes.size() >= 5)
        later.push_back(MeanReturn(*j->result, 2, 5));
    }
    const Stats s = Summarize(later);
    const double bound = kPendulumV1Best * 1.05;
    md << "- Pendulum-v1, SINDy-RL with iLQR, episodes 2–5: " << Fixed(s.mean, 1) << " against ≥ "
       << Fixed(bound, 1) << " (within 5 % of the best achievable, about "
       << Fixed(kPendulumV1Best, 0) << "): " << (s.n && s.mean >= bound ? "met" : "not met")
       << ".\n";
  }
  if (const int k = ExperimentIndex("cartpole-sindy-ilqr"); k >= 0 && !JobsOf(jobs, k).empty()) {
    int within = 0, n = 0;
    for (const Job* j : JobsOf(jobs, k)) {
      if (!j->result) continue;
      ++n;
      const int64_t up = StepsUntilUpright(*j->result);
      within += up >= 0 && up <= kCartpoleIlqrSteps;
    }
    md << "- Cart-pole, SINDy-RL with iLQR: up and staying up within " << kCartpoleIlqrSteps
       << " environment steps in " << within << " of " << n << " seeds (target: all).\n";
  }
  if (const auto [ok, n] = Successes(jobs, "cdp-oracle-ilqr"); n > 0) {
    md << "- Cart-double-pendulum, the true model with iLQR: success in " << ok << " of " << n
       << " seeds (target: all).\n";
  }
  if (!lqr.empty()) {
    int ok = 0;
    for (const LqrBalance& r : lqr) ok += r.success;
    md << "- LQR from the SINDy cart-pole model: holds the true cart-pole from |θ − π| = "
       << Fixed(kLqrBalanceTilt, 1) << " in " << ok << " of " << lqr.size()
       << " seeds (target: all).\n";
  }
}

void LqrTable(const std::vector<LqrBalance>& lqr, std::ostream& md) {
  if (lqr.empty()) return;
  md << "\n### LQR balance of the cart-pole from its SINDy model\n\n"
     << "Per seed: " << kLqrBalanceTransitions
     << " transitions of the true cart-pole from states drawn near the upright (|x| ≤ 0.5, "
        "|ẋ| ≤ 0.5, |θ − π| ≤ 0.3, |θ̇| ≤ 1) under uniform random forces, one session with "
        "an explicit polynomial library of degree "
     << kLqrBalanceDegree
     << ", one refit, the gain from `POST .../lqr` at the upright (Q, R from the session's "
        "cost), and u = −K·(o − o*) alone on the true cart-pole for 400 steps from θ = π ± "
     << Fixed(kLqrBalanceTilt, 1)
     << " (the sign alternating with the seed).\n\n"
        "| seed | success | max \\|θ − π\\|, last 100 | max \\|u\\| | K (x, ẋ, cos θ, sin θ, θ̇) | "
        "closed-loop spectral radius |\n|---|---|---|---|---|---|\n";
  for (const LqrBalance& r : lqr) {
    md << "| " << r.seed << " | ";
    if (!r.error.empty()) {
      md << "failed: " << r.error << " | | | | |\n";
      continue;
    }
    std::string k;
    for (double g : r.gain) k += (k.empty() ? "" : ", ") + Fixed(g, 2);
    md << (r.success ? "yes" : "no") << " | " << Fixed(r.max_error, 4) << " | "
       << Fixed(r.max_force, 2) << " | " << k << " | " << Fixed(r.spectral_radius, 3) << " |\n";
  }
}

}  // namespace

bool HasGradientRows(const std::vector<Job>& jobs) {
  for (size_t i : ExperimentsIn(jobs)) {
    if (IsGradientRow(Experiments()[i])) return true;
  }
  return false;
}

void WriteGradientPlanning(const std::vector<Job>& jobs, const std::vector<LqrBalance>& lqr,
                           std::ostream& md) {
  if (!HasGradientRows(jobs) && lqr.empty()) return;
  const auto& ex = Experiments();
  md << "\n## Gradient-based planning\n\n"
     << "The model's exact derivatives used to plan: iLQR (control-limited DDP, "
        "`docs/design.md`) beside the sampling planners' rows on each problem, the oracle (the "
        "true model in the same planner) beside each. Time is the run's wall time per "
        "environment step (simulation, HTTP and the plan; the paper's other runs share the "
        "machine, so compare rows of one report only).\n\n";
  for (const char* env : kEnvs) {
    std::vector<size_t> rows;
    for (size_t i : ExperimentsIn(jobs)) {
      const Agent& agent = FindAgent(ex[i].agent);
      // Each planner's plain row: online SINDy-RL or the oracle, no setting changed.
      const bool plain = ex[i].overrides.empty() && !ex[i].offline &&
                         (ex[i].agent == names::kSindy || ex[i].agent == names::kOracle);
      if (ex[i].env == env && agent.plans && plain) rows.push_back(i);
    }
    if (rows.empty()) continue;
    md << "\n**" << env << "**\n\n| experiment | agent | planner | result | ms per step |\n"
       << "|---|---|---|---|---|\n";
    for (size_t i : rows) {
      const auto runs = JobsOf(jobs, static_cast<int>(i));
      md << "| `" << ex[i].id << "` | " << ex[i].title << " | " << PlannerCell(ex[i]) << " | "
         << ResultCell(env, runs) << " | " << MsPerStep(runs) << " |\n";
    }
  }
  Targets(jobs, lqr, md);
  LqrTable(lqr, md);
}

std::string GradientHeadline(const std::vector<Job>& jobs, const std::vector<LqrBalance>& lqr) {
  std::string out;
  if (const auto [ok, n] = Successes(jobs, "cdp-oracle-ilqr"); n > 0) {
    out += "iLQR holds the cart-double-pendulum (true model) in " + std::to_string(ok) + " of " +
           std::to_string(n) + " seeds";
  }
  if (!lqr.empty()) {
    int ok = 0;
    for (const LqrBalance& r : lqr) ok += r.success;
    out += (out.empty() ? "" : "; ") + std::string("the SINDy cart-pole's LQR gain holds it in ") +
           std::to_string(ok) + " of " + std::to_string(lqr.size());
  }
  return out;
}

}  // namespace sindyrl
