#include "runner.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "agents.hpp"
#include "envs.hpp"
#include "http_client.hpp"
#include "planner/planner.hpp"
#include "simulate.hpp"

namespace sindyrl {

using nlohmann::json;
using nlohmann::ordered_json;

namespace {

json Vec(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

// The first action of an act/step answer, checked.
double ActionOf(const json& r, const std::string& what) {
  if (!r.is_object() || !r.contains("u") || !r["u"].is_array() || r["u"].size() != 1 ||
      !r["u"][0].is_number()) {
    throw std::runtime_error(what + ": the daemon's answer has no one-element numeric 'u'");
  }
  const double u = r["u"][0].get<double>();
  if (!std::isfinite(u)) throw std::runtime_error(what + ": the daemon's action is not finite");
  return u;
}

int64_t VersionOf(const json& r) {
  return r.is_object() && r.contains("model_version") && r["model_version"].is_number_integer()
             ? r["model_version"].get<int64_t>()
             : 0;
}

// Deletes the session when the episode ends, however it ends.
class SessionGuard {
 public:
  SessionGuard(HttpClient* http, std::string path) : http_(http), path_(std::move(path)) {}
  ~SessionGuard() {
    try {
      http_->Delete(path_);
    } catch (...) {
      // The daemon may be gone already; nothing to clean.
    }
  }

 private:
  HttpClient* http_;
  std::string path_;
};

}  // namespace

void ApplyOverride(json* body, const std::string& path, const json& value) {
  json* node = body;
  size_t start = 0;
  for (;;) {
    const size_t dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? dot : dot - start);
    if (key.empty()) throw std::invalid_argument("--set: empty field name in '" + path + "'");
    if (!node->is_object()) {
      throw std::invalid_argument("--set: '" + path +
                                  "' goes through a field that is not an object");
    }
    if (dot == std::string::npos) {
      (*node)[key] = value;
      return;
    }
    node = &(*node)[key];
    if (node->is_null()) *node = json::object();
    start = dot + 1;
  }
}

uint64_t ExplorationSeed(uint64_t seed) { return seed ^ 0xd1b54a32d192ed03ULL; }

uint64_t TrainingSeed(uint64_t seed, int episode) {
  return (seed ^ 0x8cb92ba72f3d8dd7ULL) + 0x9e3779b97f4a7c15ULL * static_cast<uint64_t>(episode);
}

RunResult RunEpisode(const RunOptions& options) {
  const auto env = MakeEnvironment(options.env);
  const Agent& agent = FindAgent(options.agent);
  const EnvDefaults defaults = env->defaults();
  const double sigma = options.noise.value_or(defaults.noise);
  if (!std::isfinite(sigma) || sigma < 0.0) {
    throw std::invalid_argument("--noise must be a finite number ≥ 0");
  }
  const int steps = options.steps.value_or(env->episode_steps());
  if (steps < 1) throw std::invalid_argument("--steps must be at least 1");
  const double dt = env->dt();
  const auto started = std::chrono::steady_clock::now();

  RunResult result;
  result.state_names = env->state_names();
  result.observation_names = env->observation_names();

  std::unique_ptr<HttpClient> http;
  std::unique_ptr<SessionGuard> guard;
  std::string base;  // /v1/sessions/{id}
  if (options.offline_transitions && !agent.offline) {
    throw std::invalid_argument("--offline applies to sindy-offline only, not " + agent.name);
  }
  if (!options.overrides.empty() && agent.driver != Agent::Driver::kSession) {
    throw std::invalid_argument("--set applies to session agents only, not " + agent.name);
  }
  if (agent.driver == Agent::Driver::kSession) {
    if (options.server.empty())
      throw std::invalid_argument("agent " + agent.name + " needs a server");
    http = std::make_unique<HttpClient>(options.server);
    json body = SessionBody(agent, *env, options.seed);
    for (const auto& [path, value] : options.overrides) ApplyOverride(&body, path, value);
    const json created = http->Post("/v1/sessions", body);
    if (!created.is_object() || !created.contains("id") || !created["id"].is_string()) {
      throw std::runtime_error("POST /v1/sessions: the daemon's answer has no string 'id'");
    }
    base = "/v1/sessions/" + created["id"].get<std::string>();
    guard = std::make_unique<SessionGuard>(http.get(), base);
  }

  auto with_act_options = [&](json body) {
    for (const auto& [k, v] : agent.act_options.items()) body[k] = v;
    return body;
  };
  int64_t version = 0, recorded_version = 0;
  auto record_model = [&](int pushed) {
    if (!options.record_models || version == recorded_version) return;
    recorded_version = version;
    result.models.push_back(
        {{"version", version}, {"step", pushed}, {"model", http->Get(base + "/model")}});
  };

  if (agent.offline) {
    // Noise-free random-action data from the initial-state distribution, its own seed.
    Rng explore(ExplorationSeed(options.seed));
    Eigen::VectorXd x = env->InitialState(&explore);
    json batch = json::array();
    const int n = options.offline_transitions.value_or(defaults.offline_transitions);
    for (int i = 0; i < n; ++i) {
      const double u = env->Clip(explore.Uniform(env->u_low(), env->u_high()));
      const Eigen::VectorXd next = env->Step(x, u, i * dt);
      batch.push_back({{"x", Vec(env->Observe(x))},
                       {"u", {u}},
                       {"x_next", Vec(env->Observe(next))},
                       {"t", i * dt}});
      x = next;
    }
    http->Post(base + "/transitions", {{"transitions", batch}});
    const json fitted = http->Post(base + "/refit", json::object());
    if (fitted.is_object() && fitted.contains("model") && fitted["model"].is_object()) {
      version = fitted["model"].value("version", int64_t{0});
    }
    record_model(0);
  }

  // agent.training_episodes: whole episodes through the session before the scored one, each
  // from its own stream, so the scored episode sees the same start and noise as every agent.
  for (int e = 1; e <= agent.training_episodes; ++e) {
    Rng train(TrainingSeed(options.seed, e));
    Eigen::VectorXd xs = env->InitialState(&train);
    Eigen::VectorXd os = env->ObserveNoisy(xs, sigma, &train);
    double us = ActionOf(http->Post(base + "/act", {{"x", Vec(os)}, {"t", 0.0}}), "training act");
    for (int k = 0; k < steps; ++k) {
      const double u = env->Clip(us);
      const Eigen::VectorXd xn = env->Step(xs, u, k * dt);
      const Eigen::VectorXd on = env->ObserveNoisy(xn, sigma, &train);
      const json transition = {{"x", Vec(os)}, {"u", {u}}, {"x_next", Vec(on)}, {"t", k * dt}};
      if (k + 1 < steps) {
        us = ActionOf(http->Post(base + "/step", {{"transition", transition}, {"t", (k + 1) * dt}}),
                      "training step");
      } else {
        http->Post(base + "/transitions", {{"transitions", {transition}}});
      }
      xs = xn;
      os = on;
    }
  }

  // The episode's own stream: initial state, then observation noise (envs.hpp).
  Rng rng(options.seed);
  std::unique_ptr<Planner> planner;
  ControlProblem problem;
  ModelPtr truth;
  if (agent.driver == Agent::Driver::kOracle) {
    planner = MakePlanner(AgentPlannerOptions(*env, options.seed));
    problem = env->Problem();
    truth = env->TrueModel();
  }

  Trajectory tr;
  Eigen::VectorXd x = env->InitialState(&rng);
  Eigen::VectorXd obs = env->ObserveNoisy(x, sigma, &rng);

  auto plan_locally = [&](const Eigen::VectorXd& o, double t) {
    if (agent.driver == Agent::Driver::kZero) return 0.0;
    return planner->Plan(*truth, problem, o, t).action(0);
  };

  double u_next = 0.0;
  if (agent.driver == Agent::Driver::kSession) {
    const json r = http->Post(base + "/act", with_act_options({{"x", Vec(obs)}, {"t", 0.0}}));
    u_next = ActionOf(r, "POST " + base + "/act");
    version = VersionOf(r);
    record_model(0);
  } else {
    u_next = plan_locally(obs, 0.0);
  }

  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const double u = env->Clip(u_next);
    const Eigen::VectorXd x_next = env->Step(x, u, t);
    const Eigen::VectorXd obs_next = env->ObserveNoisy(x_next, sigma, &rng);
    result.rows.push_back({t, x, obs, u, env->StageCost(x, u, t), version});
    tr.t.push_back(t);
    tr.x.push_back(x);
    tr.u.push_back(u);

    const double t_next = (k + 1) * dt;
    if (agent.driver == Agent::Driver::kSession) {
      const json transition = {{"x", Vec(obs)}, {"u", {u}}, {"x_next", Vec(obs_next)}, {"t", t}};
      if (k + 1 < steps) {
        const json r = http->Post(base + "/step",
                                  with_act_options({{"transition", transition}, {"t", t_next}}));
        u_next = ActionOf(r, "POST " + base + "/step");
        version = VersionOf(r);
      } else {
        const json r = http->Post(base + "/transitions", {{"transitions", {transition}}});
        version = VersionOf(r);
      }
      record_model(k + 1);
    } else if (k + 1 < steps) {
      u_next = plan_locally(obs_next, t_next);
    }
    x = x_next;
    obs = obs_next;
    if (options.progress) options.progress(k + 1, steps);
  }
  result.rows.push_back({steps * dt, x, obs, std::nullopt, std::nullopt, version});
  tr.t.push_back(steps * dt);
  tr.x.push_back(x);

  json equations = json::array();
  json agent_report = nullptr;
  if (http) {
    try {
      const json model = http->Get(base + "/model");
      if (model.contains("equations") && model["equations"].is_array()) {
        equations = model["equations"];  // null for nn and dqn, which have none
      }
      if (model.contains("agent")) agent_report = model["agent"];  // dqn: its training state
    } catch (const ApiError& e) {
      if (e.code() != "not_ready") throw;  // never fitted: no equations
    }
    result.model_history = http->Get(base + "/model/history");
  }

  ordered_json& s = result.summary;
  s["env"] = env->name();
  s["agent"] = agent.name;
  s["seed"] = options.seed;
  s["steps"] = steps;
  s["noise"] = sigma;
  const json metrics = env->Metrics(tr);  // named: a temporary would dangle in the loop
  for (const auto& [k, v] : metrics.items()) s[k] = v;
  s["final_equations"] = equations;
  s["model_version"] = version;
  if (agent.training_episodes > 0) s["training_episodes"] = agent.training_episodes;
  if (!agent_report.is_null()) s["agent_report"] = agent_report;
  s["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return result;
}

std::string TrajectoryCsv(const RunResult& result) {
  std::ostringstream csv;
  csv << "t";
  for (const auto& n : result.state_names) csv << ',' << n;
  for (const auto& n : result.observation_names) csv << ",obs_" << n;
  csv << ",u,cost,model_version\n";
  for (const RunRow& r : result.rows) {
    csv << FormatNumber(r.t);
    for (Eigen::Index i = 0; i < r.x.size(); ++i) csv << ',' << FormatNumber(r.x(i));
    for (Eigen::Index i = 0; i < r.obs.size(); ++i) csv << ',' << FormatNumber(r.obs(i));
    csv << ',' << (r.u ? FormatNumber(*r.u) : "");
    csv << ',' << (r.cost ? FormatNumber(*r.cost) : "");
    csv << ',' << r.model_version << '\n';
  }
  return csv.str();
}

void WriteRunFiles(const RunResult& result, const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create directory '" + dir + "': " + ec.message());
  auto write = [&](const std::string& name, const std::string& text) {
    const fs::path p = fs::path(dir) / name;
    std::ofstream out(p);
    out << text;
    if (!out) throw std::runtime_error("cannot write '" + p.string() + "'");
  };
  write("trajectory.csv", TrajectoryCsv(result));
  write("summary.json", result.summary.dump(2) + "\n");
  if (!result.model_history.is_null()) {
    write("model_history.json", result.model_history.dump(2) + "\n");
  }
  if (!result.models.empty()) write("models.json", result.models.dump() + "\n");
}

}  // namespace sindyrl
