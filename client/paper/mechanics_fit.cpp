#include "paper/mechanics_fit.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <stdexcept>

#include "agents.hpp"
#include "controller.hpp"
#include "envs.hpp"
#include "http_client.hpp"
#include "mechanics/mechanics.hpp"
#include "model/model_kind.hpp"
#include "runner.hpp"
#include "scoped_session.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

constexpr int kHeldOut = 400;   // states for the acceleration R²
constexpr int kRollouts = 100;  // open-loop rollouts for the angle errors
constexpr int kRollout1s = 20, kRollout2s = 40;

// A true state from the fit distribution the environment declares (Environment::fit_box).
Eigen::VectorXd RandomState(const Environment& env, Rng* rng) {
  const auto box = env.fit_box();
  if (static_cast<int>(box.size()) != env.state_dim()) {
    throw std::invalid_argument(env.name() + " declares no mechanics fit distribution");
  }
  Eigen::VectorXd x(env.state_dim());
  for (int i = 0; i < env.state_dim(); ++i) {
    x(i) = rng->Uniform(box[static_cast<size_t>(i)].first, box[static_cast<size_t>(i)].second);
  }
  return x;
}

double Action(const Environment& env, Rng* rng) {
  return env.Clip(rng->Uniform(env.u_low(), env.u_high()));
}

Eigen::VectorXd Noisy(const Eigen::VectorXd& o, double sigma, Rng* rng) {
  Eigen::VectorXd out = o;
  if (sigma > 0) {
    for (Eigen::Index i = 0; i < out.size(); ++i) out(i) += sigma * rng->Normal();
  }
  return out;
}

json Body(const Environment& env, const MechanicsFitOptions& o, const char* integrator) {
  json body = env.SessionProblem();
  json model = {{"kind", ModelKindName(ModelKind::kSindy)},
                {"derivative", "midpoint"},
                {"optimizer", {{"threshold", o.threshold}, {"alpha", 1e-5}}}};
  const char* mass_matrix = ModelFormName(ModelForm::kMassMatrix);
  if (o.form == mass_matrix) {
    model["form"] = mass_matrix;
  } else {
    model["library"] = {{"polynomial_degree", o.explicit_degree}};
  }
  body["model"] = model;
  body["refit"] = {{"every", 0}, {"window", o.transitions}};
  body["planner"] = {{"kind", PlannerKindName(PlannerOptions::Kind::kRandomShooting)},
                     {"integrator", integrator}};
  CompleteSessionBody(env, &body);
  return body;
}

// Indices of the velocities and of the angle pairs' (cos, sin) in the observation.
struct Layout {
  std::vector<int> velocities;
  std::vector<std::pair<int, int>> angles;
};

Layout LayoutOf(const Environment& env) {
  const std::vector<std::string> names = env.observation_names();
  const auto index = [&](const std::string& n) {
    return static_cast<int>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  Layout l;
  // Locals: a range-for over a member of a temporary would dangle.
  const json mechanics = env.defaults().mechanics, problem = env.SessionProblem();
  for (const json& v : mechanics["velocities"]) l.velocities.push_back(index(v));
  for (const json& a : problem["angles"]) {
    l.angles.emplace_back(index(a["cos"]), index(a["sin"]));
  }
  return l;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// R² of each velocity's acceleration: the model's from one Euler step of predict, the truth
// from the true model's derivative.
std::vector<double> HeldOutR2(const Environment& env, const Layout& l, HttpClient* http,
                              const std::string& base, uint64_t seed) {
  Rng rng(ExplorationSeed(seed) ^ 0x68656c646f7574ULL);
  const auto truth = env.TrueModel();
  ModelScratch scratch;
  std::vector<std::vector<double>> fit(l.velocities.size()), real(l.velocities.size());
  for (int i = 0; i < kHeldOut; ++i) {
    const Eigen::VectorXd o = env.Observe(RandomState(env, &rng));
    const double u = Action(env, &rng);
    const json p = http->Post(base + "/predict", {{"x", JsonVector(o)}, {"u", {{u}}}});
    Eigen::MatrixXd xdot;
    truth->Derivative(o.transpose(), Eigen::MatrixXd::Constant(1, 1, u), 0.0, &xdot, &scratch);
    for (size_t k = 0; k < l.velocities.size(); ++k) {
      const int v = l.velocities[k];
      fit[k].push_back((p["states"][1][v].get<double>() - o(v)) / env.dt());
      real[k].push_back(xdot(0, v));
    }
  }
  std::vector<double> r2;
  for (size_t k = 0; k < fit.size(); ++k) {
    double mean = 0, ss = 0, res = 0;
    for (double y : real[k]) mean += y / static_cast<double>(real[k].size());
    for (size_t i = 0; i < real[k].size(); ++i) {
      ss += (real[k][i] - mean) * (real[k][i] - mean);
      res += (real[k][i] - fit[k][i]) * (real[k][i] - fit[k][i]);
    }
    r2.push_back(1.0 - res / ss);
  }
  return r2;
}

// Median over rollouts of the largest angle error after 1 s and 2 s (RK4 rollouts in predict).
std::pair<double, double> RolloutErrors(const Environment& env, const Layout& l, HttpClient* http,
                                        const std::string& base, uint64_t seed) {
  Rng rng(ExplorationSeed(seed) ^ 0x726f6c6c6f7574ULL);
  std::vector<double> e1, e2;
  for (int i = 0; i < kRollouts; ++i) {
    Eigen::VectorXd x = RandomState(env, &rng);
    const Eigen::VectorXd o0 = env.Observe(x);
    json u = json::array();
    std::vector<Eigen::VectorXd> truth;
    for (int k = 0; k < kRollout2s; ++k) {
      const double a = Action(env, &rng);
      u.push_back({a});
      x = env.Step(x, a, k * env.dt());
      truth.push_back(env.Observe(x));
    }
    const json p = http->Post(base + "/predict", {{"x", JsonVector(o0)}, {"u", u}});
    const auto error = [&](int k) {
      double worst = 0;
      for (const auto& [c, s] : l.angles) {
        const json& row = p["states"][k];
        // A rollout that diverged answers null: the largest error there is.
        if (!row[s].is_number() || !row[c].is_number()) return M_PI;
        const double fit = std::atan2(row[s].get<double>(), row[c].get<double>());
        const double real = std::atan2(truth[k - 1](s), truth[k - 1](c));
        worst = std::max(worst, std::abs(WrapAngle(fit - real)));
      }
      return std::isfinite(worst) ? worst : M_PI;
    };
    e1.push_back(error(kRollout1s));
    e2.push_back(error(kRollout2s));
  }
  return {Median(e1), Median(e2)};
}

json Transitions(const Environment& env, const MechanicsFitOptions& o) {
  Rng rng(ExplorationSeed(o.seed) ^ 0x6d656368616e6963ULL);
  json batch = json::array();
  for (int i = 0; i < o.transitions; ++i) {
    const Eigen::VectorXd x = RandomState(env, &rng);
    const double u = Action(env, &rng);
    const Eigen::VectorXd next = env.Step(x, u, 0.0);
    batch.push_back({{"x", JsonVector(Noisy(env.Observe(x), o.sigma, &rng))},
                     {"u", {u}},
                     {"x_next", JsonVector(Noisy(env.Observe(next), o.sigma, &rng))},
                     {"t", i * env.dt()}});
  }
  return {{"transitions", batch}};
}

}  // namespace

MechanicsFit RunMechanicsFit(const std::string& server, const MechanicsFitOptions& options) {
  MechanicsFit r;
  r.options = options;
  try {
    const auto env = MakeEnvironment(options.env);
    const Layout layout = LayoutOf(*env);
    HttpClient http(server);
    const json data = Transitions(*env, options);
    // Euler for the one-step accelerations, RK4 for the rollouts; the same data fits both.
    ScopedSession euler(&http, Body(*env, options, "euler"));
    ScopedSession rk4(&http, Body(*env, options, "rk4"));
    http.Post(euler.base() + "/transitions", data);
    http.Post(rk4.base() + "/transitions", data);
    const auto started = std::chrono::steady_clock::now();
    http.Post(euler.base() + "/refit", json::object());
    r.fit_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    http.Post(rk4.base() + "/refit", json::object());
    r.model = http.Get(euler.base() + "/model");
    // The fitted terms: the velocity rows' right-hand sides and, for the mass-matrix form,
    // their left-hand sides' off-diagonal terms (the kinematic rows are exact, not fitted).
    for (const int v : layout.velocities) {
      for (const json& c : r.model["coefficients"][static_cast<size_t>(v)]) {
        r.nonzero += c.get<double>() != 0.0;
      }
    }
    if (r.model.contains("mass_matrix")) {
      for (const json& row : r.model["mass_matrix"]) {
        for (size_t k = 1; k < row["coefficients"].size(); ++k) {
          r.nonzero += row["coefficients"][k].get<double>() != 0.0;
        }
      }
    }
    r.r2 = HeldOutR2(*env, layout, &http, euler.base(), options.seed);
    std::tie(r.angle_error_1s, r.angle_error_2s) =
        RolloutErrors(*env, layout, &http, rk4.base(), options.seed);
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

json MechanicsFitJson(const MechanicsFit& r) {
  const MechanicsFitOptions& o = r.options;
  json out = {{"env", o.env},
              {"form", o.form},
              {"transitions", o.transitions},
              {"sigma", o.sigma},
              {"seed", o.seed},
              {"r2", r.r2},
              {"angle_error_1s", r.angle_error_1s},
              {"angle_error_2s", r.angle_error_2s},
              {"fit_seconds", r.fit_seconds},
              {"nonzero", r.nonzero}};
  if (o.form == ModelFormName(ModelForm::kExplicit)) out["explicit_degree"] = o.explicit_degree;
  if (r.model.is_object() && r.model.contains("equations")) out["equations"] = r.model["equations"];
  if (r.model.is_object() && r.model.contains("mass_matrix")) {
    out["mass_matrix"] = r.model["mass_matrix"];
  }
  if (!r.error.empty()) out["error"] = r.error;
  return out;
}

}  // namespace sindyrl
