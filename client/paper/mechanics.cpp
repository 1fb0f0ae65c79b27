#include "paper/mechanics.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "envs.hpp"
#include "mechanics/mechanics.hpp"
#include "names.hpp"
#include "paper/beyond.hpp"
#include "paper/stats.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

// The settings (thresholds chosen on seeds 100–104, docs/experiments.md): the cart-pole's 0.08
// drops a spurious cos θ·sin θ term the midpoint target leaves at about 0.06 and keeps the
// friction (0.1); the cart-double-pendulum's friction term is 0.1/1.5 = 0.067, so 0.05 there.
struct Setting {
  const char* env;
  ModelForm form;
  int transitions;
  double sigma;
  double threshold;
};
constexpr Setting kSettings[] = {
    {names::kCartpole, ModelForm::kMassMatrix, 400, 0.0, 0.08},
    {names::kCartpole, ModelForm::kMassMatrix, 400, 0.05, 0.08},
    {names::kCartpole, ModelForm::kExplicit, 400, 0.0, 0.05},
    {names::kCartDoublePendulum, ModelForm::kMassMatrix, 2000, 0.0, 0.05},
    {names::kCartDoublePendulum, ModelForm::kExplicit, 2000, 0.0, 0.05},
};

// One term of a true equation: the velocity row it is in, its name with the factors in any
// order, and its coefficient with the row's own acceleration's coefficient 1.
struct TrueTerm {
  const char* row;
  const char* term;
  double value;
};
// Cart-pole (M = 0.5, m = 0.5, l = 0.5, b = 0.1, g = 9.82), rows divided by M + m and m·l²/3.
constexpr TrueTerm kCartpoleTruth[] = {
    {"xdot", "cos_th (thdot)'", 0.125},
    {"xdot", "u", 1.0},
    {"xdot", "xdot", -0.1},
    {"xdot", "sin_th thdot^2", 0.125},
    {"thdot", "cos_th (xdot)'", 3.0},
    {"thdot", "sin_th", -29.46},
};
// Cart-double-pendulum (benchmark constants), rows divided by M_t = 1.5, J₁ = 0.24, J₂ = 0.06;
// cos(θ₁ − θ₂) and sin(θ₁ − θ₂) expanded into the trig basis.
constexpr TrueTerm kCdpTruth[] = {
    {"xdot", "cos_th1 (th1dot)'", 0.3},
    {"xdot", "cos_th2 (th2dot)'", 0.1},
    {"xdot", "u", 1.0 / 1.5},
    {"xdot", "xdot", -0.1 / 1.5},
    {"xdot", "sin_th1 th1dot^2", 0.3},
    {"xdot", "sin_th2 th2dot^2", 0.1},
    {"th1dot", "cos_th1 (xdot)'", 1.875},
    {"th1dot", "cos_th1 cos_th2 (th2dot)'", 0.375},
    {"th1dot", "sin_th1 sin_th2 (th2dot)'", 0.375},
    {"th1dot", "sin_th1", -18.4125},
    {"th1dot", "sin_th1 cos_th2 th2dot^2", -0.375},
    {"th1dot", "cos_th1 sin_th2 th2dot^2", 0.375},
    {"th2dot", "cos_th2 (xdot)'", 2.5},
    {"th2dot", "cos_th1 cos_th2 (th1dot)'", 1.5},
    {"th2dot", "sin_th1 sin_th2 (th1dot)'", 1.5},
    {"th2dot", "sin_th2", -24.55},
    {"th2dot", "sin_th1 cos_th2 th1dot^2", 1.5},
    {"th2dot", "cos_th1 sin_th2 th1dot^2", -1.5},
};

// A term's factors sorted, so "cos_th2 sin_th1" and "sin_th1 cos_th2" are one term.
std::string Canonical(const std::string& term) {
  std::istringstream in(term);
  std::vector<std::string> f;
  for (std::string w; in >> w;) f.push_back(w);
  std::sort(f.begin(), f.end());
  std::string out;
  for (const std::string& w : f) out += (out.empty() ? "" : " ") + w;
  return out;
}

// (row, canonical term) → coefficient of a mass-matrix model's velocity rows: the left-hand
// side's off-diagonal terms and the right-hand side's nonzero ones.
std::map<std::pair<std::string, std::string>, double> Terms(const json& model) {
  std::map<std::pair<std::string, std::string>, double> out;
  if (!model.is_object() || !model.contains("mass_matrix")) return out;
  const auto& names = model["state_names"];
  const auto& features = model["features"];
  for (const json& row : model["mass_matrix"]) {
    const std::string state = row["state"];
    for (size_t k = 1; k < row["terms"].size(); ++k) {  // 0: the row's own acceleration
      const double c = row["coefficients"][k].get<double>();
      if (c != 0.0) out[{state, Canonical(row["terms"][k])}] = c;
    }
    const size_t i =
        static_cast<size_t>(std::find(names.begin(), names.end(), state) - names.begin());
    for (size_t k = 0; k < features.size(); ++k) {
      const double c = model["coefficients"][i][k].get<double>();
      if (c != 0.0) out[{state, Canonical(features[k])}] = c;
    }
  }
  return out;
}

std::vector<const MechanicsFit*> Of(const std::vector<MechanicsFit>& fits, const Setting& s) {
  std::vector<const MechanicsFit*> out;
  for (const MechanicsFit& f : fits) {
    const MechanicsFitOptions& o = f.options;
    if (o.env == s.env && o.form == ModelFormName(s.form) && o.sigma == s.sigma) out.push_back(&f);
  }
  return out;
}

std::string MeanStdCell(const std::vector<double>& v, int digits) {
  const Stats st = Summarize(v);
  return st.n ? Fixed(st.mean, digits) + " ± " + Fixed(st.std, digits) : "—";
}

// Seeds whose model holds exactly the true terms (no missing, no spurious one).
template <size_t N>
int ExactSupport(const std::vector<const MechanicsFit*>& runs, const TrueTerm (&truth)[N]) {
  int exact = 0;
  for (const MechanicsFit* f : runs) {
    const auto terms = Terms(f->model);
    bool ok = terms.size() == N;
    for (const TrueTerm& t : truth) ok = ok && terms.count({t.row, Canonical(t.term)});
    exact += ok;
  }
  return exact;
}

void QualityTable(const std::vector<MechanicsFit>& fits, std::ostream& md) {
  md << "| system | form | transitions | σ | held-out acceleration R² (per velocity) | median "
        "angle error after 1 s / 2 s (rad) | terms | fit (ms) "
        "|\n|---|---|---|---|---|---|---|---|\n";
  for (const Setting& s : kSettings) {
    const auto runs = Of(fits, s);
    if (runs.empty()) continue;
    std::vector<std::vector<double>> r2;
    std::vector<double> e1, e2, terms, ms;
    int failed = 0;
    for (const MechanicsFit* f : runs) {
      if (!f->error.empty()) {
        ++failed;
        continue;
      }
      if (r2.size() < f->r2.size()) r2.resize(f->r2.size());
      for (size_t k = 0; k < f->r2.size(); ++k) r2[k].push_back(f->r2[k]);
      e1.push_back(f->angle_error_1s);
      e2.push_back(f->angle_error_2s);
      terms.push_back(static_cast<double>(f->nonzero));
      ms.push_back(1000.0 * f->fit_seconds);
    }
    std::string r2cell;
    for (const auto& v : r2) r2cell += (r2cell.empty() ? "" : " / ") + Fixed(Summarize(v).mean, 4);
    md << "| " << s.env << " | " << ModelFormName(s.form) << " | " << Count(s.transitions) << " | "
       << s.sigma << " | " << (r2cell.empty() ? "—" : r2cell) << " | "
       << Fixed(Summarize(e1).mean, 3) << " / " << Fixed(Summarize(e2).mean, 3) << " | "
       << Fixed(Summarize(terms).mean, 1) << " | " << Fixed(Summarize(ms).mean, 1) << " |";
    if (failed)
      md << " (" << failed << " of " << runs.size() << " failed: " << runs[0]->error << ")";
    md << "\n";
  }
}

template <size_t N>
void TermTable(const std::vector<const MechanicsFit*>& runs, const TrueTerm (&truth)[N],
               std::ostream& md) {
  md << "| row | term | truth | fitted (mean ± std over seeds) | relative error |\n"
        "|---|---|---|---|---|\n";
  for (const TrueTerm& t : truth) {
    std::vector<double> v;
    for (const MechanicsFit* f : runs) {
      const auto terms = Terms(f->model);
      const auto it = terms.find({t.row, Canonical(t.term)});
      v.push_back(it == terms.end() ? 0.0 : it->second);
    }
    const Stats s = Summarize(v);
    md << "| " << t.row << " | `" << t.term << "` | " << Fixed(t.value, 4) << " | "
       << MeanStdCell(v, 4) << " | "
       << Fixed(100.0 * std::abs(s.mean - t.value) / std::abs(t.value), 2) << " % |\n";
  }
}

// The cart-pole's constants from its mass-matrix equations: θ̈ + (3/(2l))·cos θ·ẍ = −(3g/(2l))·sin θ
// and ẍ + (m·l/(2(M+m)))·cos θ·θ̈ = u/(M+m) − b/(M+m)·ẋ + ...
void CartpoleConstants(const std::vector<const MechanicsFit*>& runs, std::ostream& md) {
  std::vector<double> l, g, total, b, m;
  for (const MechanicsFit* f : runs) {
    const auto t = Terms(f->model);
    const auto at = [&](const char* row, const char* term) {
      const auto it = t.find({row, Canonical(term)});
      return it == t.end() ? NAN : it->second;
    };
    const double coupling = at("thdot", "cos_th (xdot)'"), gravity = at("thdot", "sin_th");
    const double force = at("xdot", "u"), friction = at("xdot", "xdot");
    const double lean = at("xdot", "cos_th (thdot)'");
    l.push_back(1.5 / coupling);
    g.push_back(-gravity / coupling);
    total.push_back(1.0 / force);
    b.push_back(-friction / force);
    m.push_back(2.0 * lean / (force * (1.5 / coupling)));
  }
  md << "\nThe cart-pole's constants read off its equations (noise-free fits): l = "
     << MeanStdCell(l, 4) << " m (0.5), g = " << MeanStdCell(g, 3)
     << " (9.82), M + m = " << MeanStdCell(total, 4) << " kg (1.0), b = " << MeanStdCell(b, 4)
     << " N·s/m (0.1), m = " << MeanStdCell(m, 4) << " kg (0.5).\n";
}

bool IsMassMatrixRow(const Experiment& e) {
  return e.Setting("model.form") == json(ModelFormName(ModelForm::kMassMatrix));
}

bool HasMassMatrixRows(const std::vector<Job>& jobs) {
  for (size_t i : ExperimentsIn(jobs)) {
    if (IsMassMatrixRow(Experiments()[i])) return true;
  }
  return false;
}

// The rows that plan with a learned mass-matrix model, per seed: the environment steps until it
// first stays up (exploration and earlier episodes counted), success per episode.
void ClosedLoop(const std::vector<Job>& jobs, std::ostream& md) {
  if (!HasMassMatrixRows(jobs)) return;
  md << "\nIn the loop (SINDy-RL online with the mass-matrix form, episodes of 400 steps in one "
        "session):\n\n| experiment | seed | success per episode | stays up from (environment "
        "steps) | PILCO's cost, last episode |\n|---|---|---|---|---|\n";
  for (size_t i : ExperimentsIn(jobs)) {
    const Experiment& e = Experiments()[i];
    if (!IsMassMatrixRow(e)) continue;
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      md << "| `" << e.id << "` | " << j->seed << " | ";
      if (!j->result) {
        md << "failed: " << j->error << " | | |\n";
        continue;
      }
      std::string per;
      for (const auto& ep : j->result->episodes) {
        per += (per.empty() ? "" : ", ") +
               std::string(ep.summary.value("success", false) ? "yes" : "no");
      }
      const int64_t up = StepsUntilUpright(*j->result);
      const auto& last = j->result->episodes.back().summary;
      md << per << " | " << (up >= 0 ? Count(up) : "—") << " | "
         << (last.contains("pilco_cost") && last["pilco_cost"].is_number()
                 ? Fixed(last["pilco_cost"].get<double>(), 3)
                 : "—")
         << " |\n";
    }
  }
}

}  // namespace

std::vector<MechanicsFitOptions> MechanicsFitPlan(const std::vector<Job>& jobs, int seeds) {
  bool mechanical = false;
  for (size_t i : ExperimentsIn(jobs)) {
    const std::string& env = Experiments()[i].env;
    mechanical = mechanical || !MakeEnvironment(env)->defaults().mechanics.is_null();
  }
  std::vector<MechanicsFitOptions> out;
  if (!mechanical) return out;
  for (const Setting& s : kSettings) {
    for (int seed = 0; seed < seeds; ++seed) {
      MechanicsFitOptions o;
      o.env = s.env;
      o.form = ModelFormName(s.form);
      o.transitions = s.transitions;
      o.sigma = s.sigma;
      o.threshold = s.threshold;
      o.seed = static_cast<uint64_t>(seed);
      out.push_back(o);
    }
  }
  return out;
}

void WriteMassMatrixModels(const std::vector<Job>& jobs, const std::vector<MechanicsFit>& fits,
                           std::ostream& md) {
  if (fits.empty() && !HasMassMatrixRows(jobs)) return;
  md << "\n## Mass-matrix models\n\n"
     << "Mechanics written as mechanics write it, M(q)·ẅ = r(q, w, u) (`model.form: "
        "\"mass_matrix\"`, `docs/design.md`), against the explicit polynomial library, fitted "
        "through the API on the same random transitions (states uniform over the cart within "
        "±1 m, every angle, swing-up speeds; uniform random forces; midpoint targets) and "
        "judged on data the fit never saw: the acceleration R² of each velocity over 400 "
        "held-out states, and the largest angle error of 100 open-loop rollouts (RK4, random "
        "forces) after 1 s and 2 s, median over rollouts; mean over seeds. \"terms\": the "
        "velocity rows' nonzero terms, both sides (the kinematic rows are exact, not fitted; "
        "the true cart-pole has 6, the cart-double-pendulum 18). Settings chosen on seeds "
        "100–104: STLSQ threshold 0.08 on the cart-pole, 0.05 on the cart-double-pendulum "
        "(its friction term is 0.067); the explicit form at degree 3.\n\n";
  QualityTable(fits, md);
  ClosedLoop(jobs, md);
  const auto cartpole = Of(fits, kSettings[0]);
  if (!cartpole.empty()) {
    md << "\n### Recovered terms: the cart-pole (400 transitions, noise-free)\n\nExactly the "
          "true terms in "
       << ExactSupport(cartpole, kCartpoleTruth) << " of " << cartpole.size()
       << " seeds; with σ = 0.05 in " << ExactSupport(Of(fits, kSettings[1]), kCartpoleTruth)
       << " of " << Of(fits, kSettings[1]).size() << ".\n\n";
    TermTable(cartpole, kCartpoleTruth, md);
    CartpoleConstants(cartpole, md);
  }
  const auto cdp = Of(fits, kSettings[3]);
  if (!cdp.empty()) {
    md << "\n### Recovered terms: the cart-double-pendulum (2,000 transitions, noise-free)\n\n"
          "Exactly the 18 true terms in "
       << ExactSupport(cdp, kCdpTruth) << " of " << cdp.size() << " seeds.\n\n";
    TermTable(cdp, kCdpTruth, md);
  }
  for (const auto* runs : {&cartpole, &cdp}) {
    if (runs->empty() || !(*runs)[0]->model.contains("equations")) continue;
    md << "\n<details><summary>" << (*runs)[0]->options.env << ", seed " << (*runs)[0]->options.seed
       << ": the fitted equations</summary>\n\n```\n";
    for (const json& e : (*runs)[0]->model["equations"]) md << e.get<std::string>() << "\n";
    md << "```\n\n</details>\n";
  }
}

std::string MassMatrixHeadline(const std::vector<MechanicsFit>& fits) {
  const auto cartpole = Of(fits, kSettings[0]);
  const auto cdp = Of(fits, kSettings[3]);
  std::string out;
  if (!cartpole.empty()) {
    out += "cart-pole: exactly the 6 true terms in " +
           std::to_string(ExactSupport(cartpole, kCartpoleTruth)) + " of " +
           std::to_string(cartpole.size()) + " seeds";
  }
  if (!cdp.empty()) {
    out += (out.empty() ? "" : "; ") + std::string("cart-double-pendulum: the 18 true terms in ") +
           std::to_string(ExactSupport(cdp, kCdpTruth)) + " of " + std::to_string(cdp.size());
  }
  return out;
}

}  // namespace sindyrl
