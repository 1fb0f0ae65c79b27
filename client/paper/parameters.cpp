#include "paper/parameters.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>
#include <utility>

#include "envs.hpp"
#include "names.hpp"
#include "paper/report.hpp"
#include "paper/stats.hpp"

namespace sindyrl {

using nlohmann::json;
using nlohmann::ordered_json;

namespace {

constexpr double kLagStep = 0.05;  // s, the resolution of the ramp lag's search
constexpr double kRampEnd = 15.0, kSteadyFrom = 30.0;

// (state, feature) of the terms the true dynamics have. A discrete map also carries each
// state's own previous value (x[k+1] = x[k] + dt·ẋ).
using Term = std::pair<std::string, std::string>;
std::vector<Term> TrueTerms(const std::string& env, bool discrete) {
  std::vector<Term> t = ReportOf(env).true_terms;
  if (discrete) {
    for (const std::string& s : MakeEnvironment(env)->observation_names()) {
      if (std::find(t.begin(), t.end(), Term{s, s}) == t.end()) t.push_back({s, s});
    }
  }
  return t;
}

bool IsSparse(const json& model) {
  return model.is_object() && model.contains("features") && model["features"].is_array() &&
         model.contains("coefficients") && model["coefficients"].is_array();
}

// Index of a name in a JSON array of strings, or -1.
int IndexOf(const json& names, const std::string& name) {
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i].get<std::string>() == name) return static_cast<int>(i);
  }
  return -1;
}

double Coefficient(const json& model, const std::string& state, const std::string& feature) {
  const int s = IndexOf(model["state_names"], state);
  const int f = IndexOf(model["features"], feature);
  if (s < 0 || f < 0) return 0.0;
  return model["coefficients"][static_cast<size_t>(s)][static_cast<size_t>(f)].get<double>();
}

// The physical pair of an equation's coefficients: a = −c(feature) and the damping −c(own
// state); for a map, a = −c/dt and damping (1 − c)/dt.
std::pair<double, double> Physics(const json& model, const std::string& state,
                                  const std::string& stiffness_feature, bool discrete, double dt) {
  const double a = -Coefficient(model, state, stiffness_feature);
  const double d = Coefficient(model, state, state);
  if (discrete) return {a / dt, (1.0 - d) / dt};
  return {a, -d};
}

struct Spurious {
  int count = 0;    // nonzero coefficients outside the true terms
  int missing = 0;  // true terms that are zero
  std::vector<std::pair<double, std::string>> by_inclusion;  // ensemble: (probability, term)
  double min_true_inclusion = std::numeric_limits<double>::quiet_NaN();
  int spurious_over_half = 0;
};

Spurious Terms(const json& model, const std::vector<Term>& truth) {
  Spurious out;
  const json& states = model["state_names"];
  const json& features = model["features"];
  const bool ensemble = model.contains("ensemble") && model["ensemble"].is_object();
  for (size_t s = 0; s < states.size(); ++s) {
    for (size_t f = 0; f < features.size(); ++f) {
      const Term term{states[s].get<std::string>(), features[f].get<std::string>()};
      const bool is_true = std::find(truth.begin(), truth.end(), term) != truth.end();
      const bool nonzero = model["coefficients"][s][f].get<double>() != 0.0;
      if (is_true && !nonzero) ++out.missing;
      if (!is_true && nonzero) ++out.count;
      if (!ensemble) continue;
      const double p = model["ensemble"]["inclusion_probability"][s][f].get<double>();
      if (is_true) {
        out.min_true_inclusion =
            std::isnan(out.min_true_inclusion) ? p : std::min(out.min_true_inclusion, p);
      } else if (p > 0.0) {
        if (p > 0.5) ++out.spurious_over_half;
        out.by_inclusion.push_back({p, "(" + term.first + ")' " + term.second});
      }
    }
  }
  std::sort(out.by_inclusion.rbegin(), out.by_inclusion.rend());
  return out;
}

// The time shift τ ∈ [0, 10] s that best aligns the ω² estimates of the start-up ramp with
// the truth: argmin Σ (ω̂²(t) − ω²(t − τ))² over the fits available at t ≤ 15 s.
double RampLag(const std::vector<ParameterEstimate>& estimates) {
  double best = std::numeric_limits<double>::infinity(), lag = 0.0;
  for (int k = 0; k <= 200; ++k) {
    const double tau = k * kLagStep;
    double sse = 0.0;
    for (const ParameterEstimate& p : estimates) {
      if (p.t > kRampEnd) continue;
      const double e = p.omega2 - OscillatorOmega2(std::max(0.0, p.t - tau));
      sse += e * e;
    }
    if (sse < best) {
      best = sse;
      lag = tau;
    }
  }
  return lag;
}

std::string DerivativeOf(const Experiment& e) {
  const json d = e.Setting("model.derivative");
  return d.is_string() ? d.get<std::string>() : "forward";
}

std::string ModeOf(const Experiment& e) {
  const json u = e.Setting("planner.uncertainty");
  return u.is_object() ? u.value("mode", "aggregate") : "aggregate";
}

bool HasEnsemble(const Experiment& e) { return !e.Setting("model.ensemble").is_null(); }

bool IsSparseAgent(const Experiment& e) {
  return (e.agent == names::kSindy || e.agent == names::kSindyOffline || e.agent == names::kLs) &&
         ReportOf(e.env).physics != EnvReport::Physics::kNone;
}

// "a / b / c" of a per-seed number from each run's parameters.
std::string PerSeed(const std::vector<const Job*>& runs, const std::vector<ordered_json>& params,
                    const char* key, int digits) {
  std::string out;
  for (size_t k = 0; k < runs.size(); ++k) {
    if (!out.empty()) out += " / ";
    const ordered_json& p = params[k];
    out += p.is_object() && p.contains(key) && p[key].is_number()
               ? Fixed(p[key].get<double>(), digits)
               : "—";
  }
  return out;
}

std::string MeanOf(const std::vector<ordered_json>& params, const char* key, int digits) {
  std::vector<double> v;
  for (const ordered_json& p : params) {
    if (p.is_object() && p.contains(key) && p[key].is_number()) v.push_back(p[key].get<double>());
  }
  const Stats s = Summarize(v);
  return s.n ? Fixed(s.mean, digits) : "—";
}

struct Row {
  size_t experiment;
  std::vector<const Job*> runs;
  std::vector<ordered_json> params;
};

std::vector<Row> Rows(const std::vector<Job>& jobs, EnvReport::Physics physics) {
  std::vector<Row> rows;
  for (const size_t i : ExperimentsIn(jobs)) {
    const Experiment& e = Experiments()[i];
    if (ReportOf(e.env).physics != physics || !IsSparseAgent(e)) continue;
    Row row{i, JobsOf(jobs, static_cast<int>(i)), {}};
    for (const Job* j : row.runs) {
      row.params.push_back(j->result ? RunParameters(e, *j->result) : ordered_json());
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

int Successes(const std::vector<const Job*>& runs) {
  int n = 0;
  for (const Job* j : runs) n += j->result && j->result->summary.value("success", false);
  return n;
}

double MeanWall(const std::vector<const Job*>& runs) {
  std::vector<double> v;
  for (const Job* j : runs) {
    if (j->result && j->result->summary.contains("wall_seconds")) {
      v.push_back(j->result->summary["wall_seconds"].get<double>());
    }
  }
  return Summarize(v).mean;
}

void PendulumParameters(const std::vector<Row>& rows, std::ostream& md) {
  md << "### Pendulum: g and b (truth 9.81 and 0.1)\n\n"
     << "From each run's final model: g = −(coefficient of `sin_th` in `thdot`'), b = "
        "−(coefficient of `thdot`); for a discrete map g = −c/dt and b = (1 − c)/dt. Spurious "
        "terms: nonzero coefficients outside the five true ones (`sin_th thdot` in `cos_th`', "
        "`cos_th thdot` in `sin_th`', `sin_th`, `thdot`, `u` in `thdot`'; a map's own "
        "`x[k]` terms also count as true). Per seed 0, 1, …; the study's rows keep the full "
        "library (`angle_identities` keep), so their 1, cos², sin² combinations count as "
        "spurious.\n\n"
     << "| experiment | σ | target | g per seed | b per seed | spurious terms per seed (mean) | "
        "swing-ups |\n|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    const Experiment& e = Experiments()[r.experiment];
    if (e.offline && HasEnsemble(e)) continue;  // the uncertainty grid has its own table
    md << "| " << e.title << " (`" << e.id << "`) | " << e.noise << " | " << DerivativeOf(e)
       << " | " << PerSeed(r.runs, r.params, "g", 3) << " | " << PerSeed(r.runs, r.params, "b", 3)
       << " | " << PerSeed(r.runs, r.params, "spurious_terms", 0) << " ("
       << MeanOf(r.params, "spurious_terms", 1) << ") | " << Successes(r.runs) << " / "
       << r.runs.size() << " |\n";
  }
  md << "\n";
}

void OscillatorParameters(const std::vector<Row>& rows, std::ostream& md) {
  md << "### Oscillator: ω² and γ (steady phase: 2 and 0.3), and the lag on the ramp\n\n"
     << "ω² = −(coefficient of `p` in `v`'), γ = −(coefficient of `v`) (a map: −c/dt and "
        "(1 − c)/dt). Steady phase: the mean over the fits whose whole window lies in t ≥ 30 s. "
        "Ramp lag: the shift τ that best aligns the ω² estimates with the truth over the "
        "start-up ramp (0–15 s), each estimate at the time its fit became available. Per seed "
        "0, 1, ….\n\n"
     << "Why forward differences read ω² = 1.9834 and γ = 0.3472 in every seed: on noise-free "
        "data of this linear system the target (x_{k+1} − x_k)/dt is exactly linear in (p, v, "
        "u), so least squares recovers the one-step map's (e^{A·dt} − I)/dt, whatever the "
        "trajectory, not A itself; its v row reads ω²·(1 − γ·dt/2 − (ω² − γ²)·dt²/6 − …) = "
        "1.9834 and γ + (ω² − γ²)·dt/2 − … = 0.3472 at ω² = 2, γ = 0.3, dt = 0.05. The "
        "midpoint target's error is O(dt²).\n\n"
     << "| experiment | target | ω² steady per seed | γ steady per seed | ramp lag (s) per seed "
        "(mean) | spurious terms (mean) | tracking MSE (mean) |\n|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    const Experiment& e = Experiments()[r.experiment];
    std::vector<double> mse;
    for (const Job* j : r.runs) {
      if (j->result && j->result->summary.contains("tracking_mse")) {
        mse.push_back(j->result->summary["tracking_mse"].get<double>());
      }
    }
    const json hl = e.Setting("refit.half_life");
    md << "| " << e.title << " (`" << e.id << "`) | " << DerivativeOf(e)
       << (hl.is_number() ? ", half-life " + Fixed(hl.get<double>(), 0) : std::string()) << " | "
       << PerSeed(r.runs, r.params, "omega2_steady", 4) << " | "
       << PerSeed(r.runs, r.params, "gamma_steady", 4) << " | "
       << PerSeed(r.runs, r.params, "omega2_ramp_lag_s", 2) << " ("
       << MeanOf(r.params, "omega2_ramp_lag_s", 2) << ") | "
       << MeanOf(r.params, "spurious_terms", 1) << " | " << Fixed(Summarize(mse).mean, 4) << " |\n";
  }
  md << "\n";
}

void EnsembleTable(const std::vector<Row>& rows, std::ostream& md) {
  md << "### Ensembles: which terms the members agree on\n\n"
     << "Inclusion probability: the fraction of the 20 members whose coefficient is nonzero "
        "(final model). Per seed: the smallest over the true terms, and the number of spurious "
        "terms above 0.5; then seed 0's three most included spurious terms.\n\n"
     << "| experiment | min. true-term inclusion per seed | spurious > 0.5 per seed | seed 0's "
        "most included spurious |\n|---|---|---|---|\n";
  for (const Row& r : rows) {
    const Experiment& e = Experiments()[r.experiment];
    if (!HasEnsemble(e)) continue;
    std::string top = "—";
    if (!r.params.empty() && r.params[0].is_object() && r.params[0].contains("top_spurious")) {
      top.clear();
      for (const auto& t : r.params[0]["top_spurious"]) {
        top += (top.empty() ? "" : ", ") + std::string("`") + t["term"].get<std::string>() + "` " +
               Fixed(t["inclusion"].get<double>(), 2);
      }
      if (top.empty()) top = "none";
    }
    md << "| `" << e.id << "` | " << PerSeed(r.runs, r.params, "min_true_inclusion", 2) << " | "
       << PerSeed(r.runs, r.params, "spurious_over_half", 0) << " | " << top << " |\n";
  }
  md << "\n";
}

// The uncertainty modes against the same rows planned with the served (median) model.
void UncertaintyTable(const std::vector<Row>& rows, std::ostream& md) {
  md << "### Uncertainty in the planner\n\n"
     << "Each mode against the same ensemble planned with its median coefficients "
        "(`aggregate`). Compute: the episode's wall time (planning, fits and the client's "
        "simulation) over the aggregate row's, so it understates the planning multiple "
        "alone.\n\n"
     << "| experiment | mode | swing-ups | first upright step per seed | episode wall s "
        "(mean) | compute × |\n|---|---|---|---|---|---|\n";
  // The aggregate row of a mode's row: the same experiment without planner.uncertainty.
  auto settings_but_mode = [](const Experiment& e) {
    std::vector<std::pair<std::string, json>> rest = e.overrides;
    std::erase_if(rest, [](const auto& o) { return o.first == "planner.uncertainty"; });
    return std::make_tuple(e.env, e.agent, e.noise, e.offline, rest);
  };
  for (const Row& r : rows) {
    const Experiment& e = Experiments()[r.experiment];
    if (!HasEnsemble(e)) continue;
    double base = std::numeric_limits<double>::quiet_NaN();
    for (const Row& other : rows) {
      const Experiment& o = Experiments()[other.experiment];
      if (HasEnsemble(o) && ModeOf(o) == "aggregate" &&
          settings_but_mode(o) == settings_but_mode(e)) {
        base = MeanWall(other.runs);
      }
    }
    std::string from;
    for (const Job* j : r.runs) from += (from.empty() ? "" : ", ") + UprightCell(j);
    const double wall = MeanWall(r.runs);
    md << "| `" << e.id << "` | " << ModeOf(e) << " | " << Successes(r.runs) << " / "
       << r.runs.size() << " | " << from << " | " << Fixed(wall, 3) << " | "
       << Fixed(wall / base, 1) << " |\n";
  }
  md << "\n";
}

bool Has(const json& names, const char* name) { return IndexOf(names, name) >= 0; }

}  // namespace

std::vector<ParameterEstimate> OscillatorEstimates(const Experiment& e, const RunResult& r) {
  const bool discrete = DerivativeOf(e) == "discrete";
  const double dt = MakeEnvironment(e.env)->dt();
  std::vector<ParameterEstimate> out;
  for (const json& m : r.models) {
    const json& model = m["model"];
    // nn models have null features and coefficients.
    if (!IsSparse(model) || !Has(model["features"], "p") || !Has(model["features"], "v") ||
        !Has(model["state_names"], "v")) {
      continue;
    }
    const auto [w2, gamma] = Physics(model, "v", "p", discrete, dt);
    out.push_back({m["step"].get<double>() * dt, w2, gamma});
  }
  return out;
}

ordered_json RunParameters(const Experiment& e, const RunResult& r) {
  if (!IsSparseAgent(e) || r.models.empty()) return nullptr;
  const json& model = r.models.back()["model"];
  if (!IsSparse(model)) return nullptr;
  const bool discrete = DerivativeOf(e) == "discrete";
  ordered_json out;
  out["derivative"] = DerivativeOf(e);
  const Spurious terms = Terms(model, TrueTerms(e.env, discrete));
  if (ReportOf(e.env).physics == EnvReport::Physics::kGravityFriction) {
    const auto [g, b] = Physics(model, "thdot", "sin_th", discrete, MakeEnvironment(e.env)->dt());
    out["g"] = g;
    out["b"] = b;
  } else {
    const auto env = MakeEnvironment(e.env);
    const json window_setting = e.Setting("refit.window");
    const double window = window_setting.is_number()
                              ? window_setting.get<double>()
                              : static_cast<double>(env->defaults().refit_window);
    const std::vector<ParameterEstimate> estimates = OscillatorEstimates(e, r);
    double w_sum = 0, g_sum = 0;
    int steady = 0;
    for (const ParameterEstimate& p : estimates) {
      if (p.t >= kSteadyFrom + window * env->dt()) {
        w_sum += p.omega2;
        g_sum += p.gamma;
        ++steady;
      }
    }
    out["omega2_steady"] = steady ? json(w_sum / steady) : json(nullptr);
    out["gamma_steady"] = steady ? json(g_sum / steady) : json(nullptr);
    out["omega2_ramp_lag_s"] = RampLag(estimates);
    const auto [w2, gamma] = Physics(model, "v", "p", discrete, env->dt());
    out["omega2_final"] = w2;
    out["gamma_final"] = gamma;
  }
  out["spurious_terms"] = terms.count;
  out["missing_true_terms"] = terms.missing;
  if (model.contains("ensemble") && model["ensemble"].is_object()) {
    out["min_true_inclusion"] = terms.min_true_inclusion;
    out["spurious_over_half"] = terms.spurious_over_half;
    ordered_json top = ordered_json::array();
    for (size_t k = 0; k < terms.by_inclusion.size() && k < 3; ++k) {
      top.push_back(
          {{"term", terms.by_inclusion[k].second}, {"inclusion", terms.by_inclusion[k].first}});
    }
    out["top_spurious"] = top;
  }
  return out;
}

std::string RecoveredHeadline(const std::vector<Job>& jobs) {
  std::string out;
  for (const auto& [id, label] : std::vector<std::pair<const char*, const char*>>{
           {"oscillator-sindy", "forward"}, {"oscillator-sindy-midpoint", "midpoint"}}) {
    const int i = ExperimentIndex(id);
    if (i < 0) continue;
    std::vector<ordered_json> params;
    for (const Job* j : JobsOf(jobs, i)) {
      if (j->result) params.push_back(RunParameters(Experiments()[i], *j->result));
    }
    if (params.empty()) continue;
    out += (out.empty() ? "oscillator's steady ω², γ (truth 2, 0.3): " : ", ") +
           std::string(label) + " " + MeanOf(params, "omega2_steady", 4) + ", " +
           MeanOf(params, "gamma_steady", 4);
  }
  const int p = ExperimentIndex("pendulum-sindy-midpoint");
  if (p >= 0 && !JobsOf(jobs, p).empty()) {
    std::vector<ordered_json> params;
    for (const Job* j : JobsOf(jobs, p)) {
      if (j->result) params.push_back(RunParameters(Experiments()[p], *j->result));
    }
    if (!params.empty()) {
      out += (out.empty() ? "" : "; ") + std::string("noisy online pendulum, midpoint: g = ") +
             MeanOf(params, "g", 3) + ", b = " + MeanOf(params, "b", 3) + " (truth 9.81, 0.1), " +
             MeanOf(params, "spurious_terms", 1) + " spurious terms";
    }
  }
  return out;
}

void WriteRecoveredParameters(const std::vector<Job>& jobs, std::ostream& md) {
  const std::vector<Row> pendulum = Rows(jobs, EnvReport::Physics::kGravityFriction);
  const std::vector<Row> oscillator = Rows(jobs, EnvReport::Physics::kStiffnessDamping);
  if (pendulum.empty() && oscillator.empty()) return;
  md << "\n## Recovered parameters\n\n"
     << "What the coefficients say about the physics under each derivative target "
        "(`model.derivative`), the angle identity (`model.library.angle_identities`), "
        "forgetting (`refit.half_life`) and ensembles (`model.ensemble`); settings and their "
        "reasons in `docs/experiments.md`.\n\n";
  if (!pendulum.empty()) PendulumParameters(pendulum, md);
  if (!oscillator.empty()) OscillatorParameters(oscillator, md);
  EnsembleTable(pendulum, md);
  UncertaintyTable(pendulum, md);
}

}  // namespace sindyrl
