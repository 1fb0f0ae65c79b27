#include "runner.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "agents.hpp"
#include "controller.hpp"
#include "envs.hpp"
#include "episode.hpp"
#include "http_client.hpp"
#include "session/session_config.hpp"
#include "simulate.hpp"

namespace sindyrl {

using nlohmann::json;
using nlohmann::ordered_json;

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

std::string TrajectoryFile(int episode, int episodes) {
  return episodes == 1 ? "trajectory.csv" : "trajectory_ep" + std::to_string(episode) + ".csv";
}

uint64_t EpisodeSeed(uint64_t seed, int episode) {
  if (episode == 1) return seed;
  return (seed ^ 0x2545f4914f6cdd1dULL) + 0xbf58476d1ce4e5b9ULL * static_cast<uint64_t>(episode);
}

uint64_t TrainingSeed(uint64_t seed, int episode) {
  return (seed ^ 0x8cb92ba72f3d8dd7ULL) + 0x9e3779b97f4a7c15ULL * static_cast<uint64_t>(episode);
}

namespace {

// The daemon session of a session agent: created from the agent's body with the overrides,
// deleted when the run ends, however it ends.
class Session {
 public:
  Session(const RunOptions& options, const Agent& agent, const Environment& env)
      : http_(options.server) {
    json body = SessionBody(agent, env, options.seed,
                            AgentPlannerOptions(env, options.planner, options.seed));
    for (const auto& [path, value] : options.overrides) ApplyOverride(&body, path, value);
    CompleteSessionBody(env, &body);
    const json created = http_.Post("/v1/sessions", body);
    if (!created.is_object() || !created.contains("id") || !created["id"].is_string()) {
      throw std::runtime_error("POST /v1/sessions: the daemon's answer has no string 'id'");
    }
    base_ = "/v1/sessions/" + created["id"].get<std::string>();
    dyna_ = body.contains("agent") && body["agent"].is_object() &&
            body["agent"].value("kind", "") == AgentKindName(AgentKind::kDyna);
  }
  ~Session() {
    try {
      http_.Delete(base_);
    } catch (...) {
      // The daemon may be gone already; nothing to clean.
    }
  }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  HttpClient* http() { return &http_; }
  const std::string& base() const { return base_; }

  // sindy-offline: noise-free random-action data from the initial-state distribution, its own
  // seed, pushed whole and fitted once. Returns the fitted model's version.
  int64_t FitOffline(const Environment& env, uint64_t seed, int n) {
    const double dt = env.dt();
    Rng explore(ExplorationSeed(seed));
    Eigen::VectorXd x = env.InitialState(&explore);
    json batch = json::array();
    for (int i = 0; i < n; ++i) {
      const double u = env.Clip(explore.Uniform(env.u_low(), env.u_high()));
      const Eigen::VectorXd next = env.Step(x, u, i * dt);
      batch.push_back({{"x", JsonVector(env.Observe(x))},
                       {"u", {u}},
                       {"x_next", JsonVector(env.Observe(next))},
                       {"t", i * dt}});
      x = next;
    }
    http_.Post(base_ + "/transitions", {{"transitions", batch}});
    const json fitted = http_.Post(base_ + "/refit", json::object());
    if (fitted.is_object() && fitted.contains("model") && fitted["model"].is_object()) {
      return fitted["model"].value("version", int64_t{0});
    }
    return 0;
  }

  // The final equations (none for nn and dqn, or before a fit) and the DQN's training state.
  void Report(json* equations, json* agent_report) {
    try {
      const json model = http_.Get(base_ + "/model");
      if (model.contains("equations") && model["equations"].is_array()) {
        *equations = model["equations"];  // null for nn and dqn, which have none
      }
      if (model.contains("agent")) *agent_report = model["agent"];  // dqn: its training state
    } catch (const ApiError& e) {
      if (e.code() != "not_ready") throw;  // never fitted: no equations
    }
  }

  // dyna: GET .../policy (its training and the sparse policy), null before the first policy.
  json Policy() {
    if (!dyna_) return nullptr;
    try {
      return http_.Get(base_ + "/policy");
    } catch (const ApiError& e) {
      if (e.code() != "not_ready") throw;
      return nullptr;
    }
  }

 private:
  HttpClient http_;
  std::string base_;
  bool dyna_ = false;
};

// The run's settings once checked: observation σ and episode length.
struct RunPlan {
  double sigma = 0.0;
  int steps = 0;
};

RunPlan CheckOptions(const RunOptions& options, const Agent& agent, const Environment& env) {
  RunPlan plan;
  plan.sigma = options.noise.value_or(env.defaults().noise);
  if (!std::isfinite(plan.sigma) || plan.sigma < 0.0) {
    throw std::invalid_argument("--noise must be a finite number ≥ 0");
  }
  plan.steps = options.steps.value_or(env.episode_steps());
  if (plan.steps < 1) throw std::invalid_argument("--steps must be at least 1");
  if (options.episodes < 1) throw std::invalid_argument("--episodes must be at least 1");
  if (!std::isfinite(options.pace) || options.pace < 0.0) {
    throw std::invalid_argument("--pace must be a finite number ≥ 0");
  }
  if (options.offline_transitions && !agent.offline) {
    throw std::invalid_argument("--offline applies to sindy-offline only, not " + agent.name);
  }
  if (!options.overrides.empty() && agent.driver != Agent::Driver::kSession) {
    throw std::invalid_argument("--set applies to session agents only, not " + agent.name);
  }
  if (options.planner && !agent.plans) {
    throw std::invalid_argument("--planner: agent " + agent.name + " does not plan");
  }
  if (agent.driver == Agent::Driver::kSession && options.server.empty()) {
    throw std::invalid_argument("agent " + agent.name + " needs a server");
  }
  return plan;
}

// What drives the episodes: the agent's controller, and its daemon session if it has one.
struct Driver {
  std::unique_ptr<Session> session;
  std::unique_ptr<Controller> controller;
  SessionController* session_controller = nullptr;  // controller, when it is a session's
};

// models: where record_models appends every new model version.
Driver MakeDriver(const RunOptions& options, const Agent& agent, const Environment& env,
                  json* models) {
  Driver d;
  switch (agent.driver) {
    case Agent::Driver::kSession: {
      d.session = std::make_unique<Session>(options, agent, env);
      SessionController::ModelObserver record = nullptr;
      if (options.record_models) {
        Session* s = d.session.get();
        record = [models, s](int64_t version, int64_t stored) {
          models->push_back({{"version", version},
                             {"step", stored},
                             {"model", s->http()->Get(s->base() + "/model")}});
        };
      }
      auto c = std::make_unique<SessionController>(d.session->http(), d.session->base(),
                                                   agent.act_options, std::move(record));
      d.session_controller = c.get();
      d.controller = std::move(c);
      break;
    }
    case Agent::Driver::kOracle:
      d.controller = std::make_unique<OracleController>(
          env, AgentPlannerOptions(env, options.planner, options.seed));
      break;
    case Agent::Driver::kZero:
      d.controller = std::make_unique<ZeroController>();
      break;
  }
  return d;
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

RunResult RunAgent(const RunOptions& options) {
  const auto env = MakeEnvironment(options.env);
  const Agent& agent = FindAgent(options.agent);
  const RunPlan plan = CheckOptions(options, agent, *env);
  const int steps = plan.steps;
  const auto started = std::chrono::steady_clock::now();

  RunResult result;
  result.state_names = env->state_names();
  result.observation_names = env->observation_names();
  Driver driver = MakeDriver(options, agent, *env, &result.models);
  Controller* controller = driver.controller.get();

  // Every environment step the agent learned from or acted in: the offline dataset, the
  // training episodes, the scored episodes so far.
  int64_t env_steps = 0;
  if (agent.offline) {
    const int n = options.offline_transitions.value_or(env->defaults().offline_transitions);
    driver.session_controller->set_model_version(driver.session->FitOffline(*env, options.seed, n));
    env_steps += n;
  }

  // agent.training_episodes: whole episodes through the session before the scored ones, each
  // from its own stream, so the scored episodes see the same starts and noise as every agent's.
  for (int e = 1; e <= agent.training_episodes; ++e) {
    Rng train(TrainingSeed(options.seed, e));
    controller->BeginEpisode(false);
    RunOneEpisode(*env, controller, &train, plan.sigma, steps, nullptr, options.pace);
    env_steps += steps;
  }

  const int total = steps * options.episodes;
  json metrics;  // the last episode's
  for (int e = 1; e <= options.episodes; ++e) {
    const auto episode_started = std::chrono::steady_clock::now();
    // The episode's own stream: initial state, then observation noise (envs.hpp).
    Rng rng(EpisodeSeed(options.seed, e));
    controller->BeginEpisode(true);
    std::function<void(int, int)> progress;
    if (options.progress) {
      const int before = steps * (e - 1);
      progress = [&options, before, total](int done, int) {
        options.progress(before + done, total);
      };
    }
    EpisodeRecord episode =
        RunOneEpisode(*env, controller, &rng, plan.sigma, steps, progress, options.pace);
    env_steps += steps;
    metrics = env->Metrics(episode.trajectory);
    EpisodeResult r;
    r.rows = std::move(episode.rows);
    r.summary["episode"] = e;
    for (const auto& [k, v] : metrics.items()) r.summary[k] = v;
    r.summary["env_steps"] = env_steps;
    r.summary["model_version"] = controller->model_version();
    r.summary["wall_seconds"] = SecondsSince(episode_started);
    result.episodes.push_back(std::move(r));
  }

  json equations = json::array();
  json agent_report = nullptr;
  json policy = nullptr;
  if (driver.session) {
    driver.session->Report(&equations, &agent_report);
    policy = driver.session->Policy();
    result.model_history = driver.session->http()->Get(driver.session->base() + "/model/history");
  }

  ordered_json& s = result.summary;
  s["env"] = env->name();
  s["agent"] = agent.name;
  s["seed"] = options.seed;
  s["steps"] = steps;
  s["noise"] = plan.sigma;
  for (const auto& [k, v] : metrics.items()) s[k] = v;
  s["final_equations"] = equations;
  s["model_version"] = controller->model_version();
  if (agent.training_episodes > 0) s["training_episodes"] = agent.training_episodes;
  if (!agent_report.is_null()) s["agent_report"] = agent_report;
  if (!policy.is_null()) s["policy"] = policy;
  s["wall_seconds"] = SecondsSince(started);
  if (options.episodes > 1) {
    ordered_json list = ordered_json::array();
    for (const EpisodeResult& r : result.episodes) list.push_back(r.summary);
    s["episodes"] = list;
  }
  return result;
}

std::string TrajectoryCsv(const RunResult& result, std::optional<size_t> index) {
  const std::vector<RunRow>& rows =
      index ? result.episodes.at(*index).rows : result.episodes.back().rows;
  std::ostringstream csv;
  csv << "t";
  for (const auto& n : result.state_names) csv << ',' << n;
  for (const auto& n : result.observation_names) csv << ",obs_" << n;
  csv << ",u,cost,model_version\n";
  for (const RunRow& r : rows) {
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
  const int n = static_cast<int>(result.episodes.size());
  // trajectory.csv is always the last episode's, as the summary's keys are.
  write("trajectory.csv", TrajectoryCsv(result));
  for (int e = 1; n > 1 && e <= n; ++e) write(TrajectoryFile(e, n), TrajectoryCsv(result, e - 1));
  write("summary.json", result.summary.dump(2) + "\n");
  if (!result.model_history.is_null()) {
    write("model_history.json", result.model_history.dump(2) + "\n");
  }
  if (!result.models.empty()) write("models.json", result.models.dump() + "\n");
}

}  // namespace sindyrl
