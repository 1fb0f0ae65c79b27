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
    json body = SessionBody(agent, env, options.seed);
    for (const auto& [path, value] : options.overrides) ApplyOverride(&body, path, value);
    const json created = http_.Post("/v1/sessions", body);
    if (!created.is_object() || !created.contains("id") || !created["id"].is_string()) {
      throw std::runtime_error("POST /v1/sessions: the daemon's answer has no string 'id'");
    }
    base_ = "/v1/sessions/" + created["id"].get<std::string>();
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

 private:
  HttpClient http_;
  std::string base_;
};

}  // namespace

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
  if (options.offline_transitions && !agent.offline) {
    throw std::invalid_argument("--offline applies to sindy-offline only, not " + agent.name);
  }
  if (!options.overrides.empty() && agent.driver != Agent::Driver::kSession) {
    throw std::invalid_argument("--set applies to session agents only, not " + agent.name);
  }
  const auto started = std::chrono::steady_clock::now();

  RunResult result;
  result.state_names = env->state_names();
  result.observation_names = env->observation_names();

  std::unique_ptr<Session> session;
  std::unique_ptr<Controller> controller;
  SessionController* session_controller = nullptr;
  switch (agent.driver) {
    case Agent::Driver::kSession: {
      if (options.server.empty()) {
        throw std::invalid_argument("agent " + agent.name + " needs a server");
      }
      session = std::make_unique<Session>(options, agent, *env);
      SessionController::ModelObserver record = nullptr;
      if (options.record_models) {
        Session* s = session.get();
        record = [&result, s](int64_t version, int64_t stored) {
          result.models.push_back({{"version", version},
                                   {"step", stored},
                                   {"model", s->http()->Get(s->base() + "/model")}});
        };
      }
      auto c = std::make_unique<SessionController>(session->http(), session->base(),
                                                   agent.act_options, std::move(record));
      session_controller = c.get();
      controller = std::move(c);
      break;
    }
    case Agent::Driver::kOracle:
      controller =
          std::make_unique<OracleController>(*env, AgentPlannerOptions(*env, options.seed));
      break;
    case Agent::Driver::kZero:
      controller = std::make_unique<ZeroController>();
      break;
  }

  if (agent.offline) {
    session_controller->set_model_version(session->FitOffline(
        *env, options.seed, options.offline_transitions.value_or(defaults.offline_transitions)));
  }

  // agent.training_episodes: whole episodes through the session before the scored one, each
  // from its own stream, so the scored episode sees the same start and noise as every agent.
  for (int e = 1; e <= agent.training_episodes; ++e) {
    Rng train(TrainingSeed(options.seed, e));
    controller->BeginEpisode(false);
    RunOneEpisode(*env, controller.get(), &train, sigma, steps, nullptr);
  }

  // The episode's own stream: initial state, then observation noise (envs.hpp).
  Rng rng(options.seed);
  controller->BeginEpisode(true);
  EpisodeRecord episode =
      RunOneEpisode(*env, controller.get(), &rng, sigma, steps, options.progress);
  result.rows = std::move(episode.rows);

  json equations = json::array();
  json agent_report = nullptr;
  if (session) {
    session->Report(&equations, &agent_report);
    result.model_history = session->http()->Get(session->base() + "/model/history");
  }

  ordered_json& s = result.summary;
  s["env"] = env->name();
  s["agent"] = agent.name;
  s["seed"] = options.seed;
  s["steps"] = steps;
  s["noise"] = sigma;
  const json metrics = env->Metrics(episode.trajectory);  // named: a temporary would dangle
  for (const auto& [k, v] : metrics.items()) s[k] = v;
  s["final_equations"] = equations;
  s["model_version"] = controller->model_version();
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
