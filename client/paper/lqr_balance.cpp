#include "paper/lqr_balance.hpp"

#include <algorithm>
#include <cmath>
#include <exception>

#include "controller.hpp"
#include "envs.hpp"
#include "http_client.hpp"
#include "model/model_kind.hpp"
#include "names.hpp"
#include "runner.hpp"
#include "scoped_session.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

// The seeds' streams, apart from the runs' (runner.hpp's EpisodeSeed and ExplorationSeed).
uint64_t DataSeed(uint64_t seed) { return ExplorationSeed(seed) ^ 0x6c71725f64617461ULL; }
uint64_t StartSeed(uint64_t seed) { return EpisodeSeed(seed, 1) ^ 0x6c71725f73746172ULL; }

json Transitions(const Environment& env, uint64_t seed) {
  Rng rng(DataSeed(seed));
  json batch = json::array();
  for (int i = 0; i < kLqrBalanceTransitions; ++i) {
    Eigen::VectorXd x(4);
    x << rng.Uniform(-0.5, 0.5), rng.Uniform(-0.5, 0.5), M_PI + rng.Uniform(-0.3, 0.3),
        rng.Uniform(-1.0, 1.0);
    const double u = env.Clip(rng.Uniform(env.u_low(), env.u_high()));
    // Each transition stands alone; t grows so none is read as an episode boundary.
    batch.push_back({{"x", JsonVector(env.Observe(x))},
                     {"u", {u}},
                     {"x_next", JsonVector(env.Observe(env.Step(x, u, 0.0)))},
                     {"t", i * env.dt()}});
  }
  return {{"transitions", batch}};
}

json SessionBodyFor(const Environment& env) {
  json body = env.SessionProblem();
  body["model"] = {{"kind", ModelKindName(ModelKind::kSindy)},
                   {"library", {{"polynomial_degree", kLqrBalanceDegree}}},
                   {"optimizer", {{"threshold", 0.05}, {"alpha", 1e-4}}}};
  body["refit"] = {{"every", 0}, {"window", kLqrBalanceTransitions}};
  return body;
}

void CloseTheLoop(const Environment& env, const Eigen::RowVectorXd& k, const Eigen::VectorXd& xs,
                  uint64_t seed, LqrBalance* r) {
  Rng rng(StartSeed(seed));
  Eigen::VectorXd x(4);
  const double sign = seed % 2 == 0 ? 1.0 : -1.0;
  x << rng.Uniform(-0.05, 0.05), rng.Uniform(-0.05, 0.05), M_PI + sign * kLqrBalanceTilt,
      rng.Uniform(-0.05, 0.05);
  Trajectory tr;
  tr.t.push_back(0.0);
  tr.x.push_back(x);
  for (int step = 0; step < env.episode_steps(); ++step) {
    const double t = step * env.dt();
    const double u = env.Clip(-(k * (env.Observe(x) - xs))(0));
    r->max_force = std::max(r->max_force, std::abs(u));
    x = env.Step(x, u, t);
    tr.u.push_back(u);
    tr.x.push_back(x);
    tr.t.push_back(t + env.dt());
  }
  const json m = env.Metrics(tr);
  r->success = m.value("success", false);
  r->max_error = m["last100_max_error"].get<double>();
}

}  // namespace

LqrBalance RunLqrBalance(const std::string& server, uint64_t seed) {
  LqrBalance r;
  r.seed = seed;
  try {
    const auto env = MakeEnvironment(names::kCartpole);
    HttpClient http(server);
    Eigen::RowVectorXd k;
    Eigen::VectorXd upright(4);
    upright << 0.0, 0.0, M_PI, 0.0;
    const Eigen::VectorXd xs = env->Observe(upright);
    {
      // Deleted before the closed loop: the gain is all the loop needs.
      const ScopedSession session(&http, SessionBodyFor(*env));
      const std::string& base = session.base();
      http.Post(base + "/transitions", Transitions(*env, seed));
      r.model_version =
          http.Post(base + "/refit", json::object())["model"]["version"].get<int64_t>();
      const json lqr = http.Post(base + "/lqr", {{"x", JsonVector(xs)}, {"u", {0.0}}});
      const json& row = lqr["K"][0];
      k.resize(static_cast<Eigen::Index>(row.size()));
      for (size_t j = 0; j < row.size(); ++j) {
        k(static_cast<Eigen::Index>(j)) = row[j].get<double>();
        r.gain.push_back(row[j].get<double>());
      }
      for (const json& e : lqr["closed_loop_eigenvalues"]) {
        r.spectral_radius =
            std::max(r.spectral_radius, std::hypot(e[0].get<double>(), e[1].get<double>()));
      }
    }
    CloseTheLoop(*env, k, xs, seed, &r);
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

json LqrBalanceJson(const LqrBalance& r) {
  json out = {{"seed", r.seed},
              {"success", r.success},
              {"last100_max_error", r.max_error},
              {"max_force", r.max_force},
              {"gain", r.gain},
              {"spectral_radius", r.spectral_radius},
              {"model_version", r.model_version}};
  if (!r.error.empty()) out["error"] = r.error;
  return out;
}

}  // namespace sindyrl
