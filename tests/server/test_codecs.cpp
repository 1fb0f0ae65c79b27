// The daemon's codecs without a daemon: session configurations of every kind through JSON and
// back, stored configurations read without the request caps, the budget's two kinds of bound,
// the messages the core's neutral field ids become, and every model kind through the store's
// binary codec and back, bit for bit, and so a dyna session's trained policy.

#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "codec/json_body.hpp"
#include "codec/policy_json.hpp"
#include "codec/session_config_codec.hpp"
#include "codec/session_json.hpp"
#include "core/error.hpp"
#include "core/random.hpp"
#include "limits/budget.hpp"
#include "session/session.hpp"
#include "store/model_codec.hpp"
#include "store/policy_codec.hpp"

namespace sindyrl {
namespace {

using nlohmann::json;

json ReadExample() {
  std::ifstream in(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_session.json");
  REQUIRE(in);
  std::stringstream text;
  text << in.rdbuf();
  return json::parse(text.str());
}

// The example pendulum session, turned into one of every learner kind.
json Config(const std::string& kind) {
  json c = ReadExample();
  c["buffer"] = {{"capacity", 500}};
  c["refit"] = {{"every", 0}, {"window", 0}, {"min_samples", 0}};
  c["planner"] = {{"kind", "random_shooting"}, {"horizon", 6}, {"population", 16}, {"seed", 3}};
  if (kind == "ls") {
    c["model"] = {
        {"kind", "ls"}, {"library", {{"polynomial_degree", 2}}}, {"optimizer", {{"alpha", 1e-5}}}};
  } else if (kind == "nn") {
    c["model"] = {{"kind", "nn"},
                  {"nn", {{"hidden", {8}}, {"steps", 5}, {"first_steps", 20}, {"seed", 9}}}};
  } else if (kind == "dqn") {
    c["agent"] = {{"kind", "dqn"}, {"hidden", {8}}, {"batch_size", 4}, {"seed", 2}};
  } else if (kind == "dyna") {
    c["agent"] = {{"kind", "dyna"},
                  {"policy",
                   {{"trainer", "gradient"},
                    {"hidden", {8}},
                    {"activation", "relu"},
                    {"train", "sync"},
                    {"steps_per_fit", 500},
                    {"rollout", {{"length", 20}, {"start", "initial"}}},
                    {"gradient", {{"horizon", 10}, {"batch", 4}}},
                    {"act", "guided"},
                    {"serve", "sparse"},
                    {"terminal", "none"},
                    {"sparse", {{"library", {{"terms", {"sin_th", "thdot"}}}}}}}}};
  } else if (kind == "ensemble") {
    c["model"]["derivative"] = "midpoint";
    c["model"]["ensemble"] = {{"n_models", 5}, {"library_ensemble", true}, {"seed", 4}};
    c["planner"]["uncertainty"] = {{"mode", "tsinf"}, {"particles", 5}};
    c["refit"]["half_life"] = 50.0;
  } else if (kind == "discrete") {
    c["model"]["derivative"] = "discrete";
    c["model"]["optimizer"]["threshold"] = 0.0025;
    c["planner"]["integrator"] = "rk4";
  } else if (kind == "cem") {
    c["planner"] = {{"kind", "cem"},   {"horizon", 6}, {"population", 16},
                    {"iterations", 2}, {"elites", 4},  {"seed", 3}};
  }
  return c;
}

std::string Message(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::vector<Transition> Pendulum(int n, uint64_t seed) {
  Rng rng(seed);
  std::vector<Transition> out;
  double th = 0.1, w = 0.0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform(-4, 4);
    Transition tr;
    tr.x = Eigen::Vector3d(std::cos(th), std::sin(th), w);
    tr.u = Eigen::VectorXd::Constant(1, u);
    const double a = -0.1 * w - 9.81 * std::sin(th) + u;
    th += 0.05 * w;
    w += 0.05 * a;
    tr.x_next = Eigen::Vector3d(std::cos(th), std::sin(th), w);
    tr.t = 0.05 * i;
    out.push_back(tr);
  }
  return out;
}

TEST_CASE("every kind's configuration goes to JSON and back unchanged", "[codec]") {
  const std::string kind =
      GENERATE("sindy", "ls", "nn", "dqn", "dyna", "cem", "ensemble", "discrete");
  CAPTURE(kind);
  const SessionConfig first = ParseSessionConfig(Config(kind), ConfigSource::kRequest);
  const json written = SessionConfigToJson(first);
  for (ConfigSource source : {ConfigSource::kRequest, ConfigSource::kStored}) {
    const SessionConfig again = ParseSessionConfig(written, source);
    CHECK(SessionConfigToJson(again) == written);
  }
  // Defaults are filled in: the written form names every field of its kind.
  CHECK(written["model"].contains("kind"));
  CHECK(written["agent"]["kind"] == (kind == "dqn" || kind == "dyna" ? kind : "mbrl"));
  if (kind == "sindy") CHECK(written["model"]["library"]["polynomial_degree"] == 2);
}

TEST_CASE("a stored configuration is read without the caps a request is held to", "[codec]") {
  json big = Config("sindy");
  big["buffer"]["capacity"] = kMaxBufferCapacity + 1;
  json wide = Config("sindy");
  wide["planner"]["population"] = 1000000;
  wide["planner"]["horizon"] = 1000;  // 1e9 rollout steps per plan, over kMaxPlanWork
  for (const json& c : {big, wide}) {
    CHECK_THAT(Message([&] { ParseSessionConfig(c, ConfigSource::kRequest); }),
               Catch::Contains("are supported"));
    CHECK_NOTHROW(ParseSessionConfig(c, ConfigSource::kStored));
  }
  // What the core cannot run is refused from either source.
  json bad = Config("sindy");
  bad["planner"]["horizon"] = 0;
  CHECK_THROWS(ParseSessionConfig(bad, ConfigSource::kStored));
}

TEST_CASE("the budget: sizes past the daemon's are 400, past the operator's limits 429",
          "[codec][limits]") {
  json c = Config("sindy");
  c["history_limit"] = kMaxHistoryLimit + 1;
  try {
    ParseSessionConfig(c, ConfigSource::kRequest);
    FAIL("accepted");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kInvalidArgument);
    CHECK_THAT(e.what(), Catch::StartsWith("history_limit is 1001; at most 1000"));
  }
  c["history_limit"] = 200;
  const SessionConfig config = ParseSessionConfig(c, ConfigSource::kRequest);
  SessionLimits limits;
  limits.max_history = 100;
  try {
    CheckSessionLimits(config, limits);
    FAIL("accepted");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kResourceExhausted);
    CHECK_THAT(e.what(),
               Catch::Contains("history_limit is 200") && Catch::Contains("--max-history"));
  }
  limits.max_history = 1000;
  limits.max_plan_budget = 16 * 6 - 1;
  CHECK_THAT(Message([&] { CheckSessionLimits(config, limits); }),
             Catch::Contains("planner.population × planner.horizon is 96") &&
                 Catch::Contains("--max-plan-budget"));
}

TEST_CASE("the core's field ids become the request's paths with the value sent", "[codec]") {
  json c = Config("sindy");
  c["planner"]["horizon"] = 10000000000LL;  // past int: the field's own range is named
  CHECK(Message([&] { ParseSessionConfig(c, ConfigSource::kRequest); }) ==
        "planner.horizon must be an integer from 1 to 1000, got 10000000000");
  c = Config("nn");
  c["model"]["nn"]["hidden"] = {8, 0};
  CHECK(Message([&] { ParseSessionConfig(c, ConfigSource::kRequest); }) ==
        "model.nn.hidden[1] must be an integer from 1 to 1024, got 0");
  c = Config("sindy");
  c["cost"]["terms"][1]["weight"] = -2;
  CHECK(Message([&] { ParseSessionConfig(c, ConfigSource::kRequest); }) ==
        "cost.terms[1].weight must be >= 0, got -2");
  c = Config("sindy");
  c["model"]["library"]["terms"] = {"sin_th*thdot", "thdot*sin_th"};
  const SessionConfig config = ParseSessionConfig(c, ConfigSource::kRequest);
  // A term's grammar is checked when the library is built, and named in the model's section.
  CHECK_THAT(Message([&] { Session s("s", config, 0.0); }),
             Catch::StartsWith("model.library.terms[0] ('sin_th*thdot') duplicates"));
}

TEST_CASE("names are counted in characters, not bytes", "[codec]") {
  json c = Config("sindy");
  std::string theta;
  for (int i = 0; i < 200; ++i) theta += "θ";  // 400 bytes of UTF-8
  c["name"] = theta;
  CHECK_NOTHROW(ParseSessionConfig(c, ConfigSource::kRequest));
  c["name"] = theta + theta;
  CHECK(Message([&] { ParseSessionConfig(c, ConfigSource::kRequest); }) ==
        "name is longer than 256 characters");
}

TEST_CASE("a repeated key in a body is refused with its path", "[codec]") {
  CHECK(Message([] { ParseJsonBody(R"({"dt": 0.05, "dt": 0.1})", false); }) ==
        "dt is given more than once; each key may appear once per object");
  CHECK(Message([] {
          ParseJsonBody(R"({"model": {"optimizer": {"alpha": 1, "alpha": 2}}})", false);
        }) == "model.optimizer.alpha is given more than once; each key may appear once per object");
  CHECK(Message([] {
          ParseJsonBody(R"({"transitions": [{"x": [1], "u": [0]}, {"u": [1], "u": [2]}]})", false);
        }) == "transitions[1].u is given more than once; each key may appear once per object");
  // The same key in sibling objects is fine.
  CHECK_NOTHROW(
      ParseJsonBody(R"({"a": {"k": 1}, "b": {"k": 2}, "c": [{"k": 1}, {"k": 2}]})", false));
}

TEST_CASE("every model kind goes through the store's codec and back, bit for bit",
          "[codec][store]") {
  const std::string kind = GENERATE("sindy", "ls", "nn", "ensemble", "discrete");
  CAPTURE(kind);
  const SessionConfig config = ParseSessionConfig(Config(kind), ConfigSource::kRequest);
  Session a("a", config, 1.0);
  a.AddTransitions(Pendulum(80, 5), {});
  const SnapshotPtr fitted = a.Refit();
  REQUIRE(fitted);
  const std::string bytes = store::EncodeModel(*fitted);
  Session b("b", config, 1.0);
  const SnapshotPtr back = store::DecodeModel(bytes, b, "test");
  CHECK(back->version == fitted->version);
  CHECK(back->at_transition == fitted->at_transition);
  CHECK(back->kind() == fitted->kind());
  CHECK(ModelSnapshotToJson(*back, config, true) == ModelSnapshotToJson(*fitted, config, true));
  if (kind == "ensemble") CHECK(back->sparse()->ensemble_size() == 5);
  CHECK(store::EncodeModel(*back) == bytes);
  // The same predictions, to the bit.
  Eigen::MatrixXd u(4, 1);
  u << 1.0, -2.0, 0.5, 3.0;
  const Eigen::VectorXd x0 = Pendulum(1, 1)[0].x;
  const Eigen::MatrixXd pa = Rollout(*fitted->dynamics(), config.Problem(), x0, 0.0, u);
  const Eigen::MatrixXd pb = Rollout(*back->dynamics(), config.Problem(), x0, 0.0, u);
  CHECK(pa == pb);
  // A record cut short or of another kind is refused, naming where.
  CHECK_THAT(Message([&] { store::DecodeModel(bytes.substr(0, bytes.size() - 3), b, "f.bin"); }),
             Catch::Contains("f.bin"));
  const SessionConfig other =
      ParseSessionConfig(Config(kind == "nn" ? "sindy" : "nn"), ConfigSource::kRequest);
  Session c("c", other, 1.0);
  CHECK_THAT(Message([&] { store::DecodeModel(bytes, c, "f.bin"); }),
             Catch::Contains("model in a session whose model.kind is"));
}

TEST_CASE("a dqn session has no model to store", "[codec][store]") {
  const SessionConfig config = ParseSessionConfig(Config("dqn"), ConfigSource::kRequest);
  Session dqn("d", config, 1.0);
  dqn.AddTransitions(Pendulum(10, 2), {});
  CHECK_THAT(Message([&] { dqn.Refit(); }), Catch::Contains("agent.kind is dqn"));
  const std::optional<json> report = LearnerReportToJson(dqn);
  REQUIRE(report);
  CHECK((*report)["kind"] == "dqn");
  CHECK((*report)["agent"]["transitions"] == 10);
  CHECK((*report)["coefficients"].is_null());
  // A model record in a dqn session's journal cannot be read back.
  Session sindy("s", ParseSessionConfig(Config("sindy"), ConfigSource::kRequest), 1.0);
  sindy.AddTransitions(Pendulum(40, 3), {});
  const std::string bytes = store::EncodeModel(*sindy.Refit());
  CHECK_THAT(Message([&] { store::DecodeModel(bytes, dqn, "f.bin"); }),
             Catch::Contains("has no model"));
}

// The example pendulum as a dyna session (set here, not through JSON: the store's codec reads
// the configuration however it was made), trained in the publishing call and small.
SessionConfig DynaConfig(PolicyTrainerOptions::Kind trainer) {
  SessionConfig c = ParseSessionConfig(Config("sindy"), ConfigSource::kRequest);
  c.agent.kind = AgentKind::kDyna;
  DynaOptions& d = c.agent.dyna;
  d.train = DynaOptions::Train::kSync;
  d.steps_per_fit = 400;
  d.trainer.kind = trainer;
  d.trainer.policy.hidden = {8, 8};
  d.trainer.rollout_length = 20;
  d.trainer.gradient.horizon = 10;
  d.trainer.gradient.batch = 8;
  d.trainer.ppo.batch = 200;
  d.trainer.ppo.minibatch = 50;
  d.trainer.ppo.epochs = 2;
  d.trainer.ppo.value_hidden = {8};
  d.sparse.samples = 400;
  d.sparse.library.polynomial_degree = 2;
  REQUIRE_FALSE(c.Validate().has_value());
  return c;
}

TEST_CASE("a trained policy goes through the store's codec and back, bit for bit",
          "[codec][store][dyna]") {
  const auto trainer =
      GENERATE(PolicyTrainerOptions::Kind::kGradient, PolicyTrainerOptions::Kind::kPpo);
  CAPTURE(PolicyTrainerKindName(trainer));
  const SessionConfig config = DynaConfig(trainer);
  Session a("a", config, 1.0);
  a.AddTransitions(Pendulum(80, 5), {});
  a.Refit();
  a.Refit();  // two trainings: a history of two
  const PolicyPtr p = a.policy();
  REQUIRE(p);
  REQUIRE(p->history.size() == 2);
  REQUIRE_FALSE(p->sparse.empty());
  CHECK(p->value.has_value() == (trainer == PolicyTrainerOptions::Kind::kPpo));

  const std::string bytes = store::EncodePolicy(*p);
  const PolicyPtr back = store::DecodePolicy(bytes, config, "test");
  REQUIRE(back);
  CHECK(store::EncodePolicy(*back) == bytes);
  CHECK(back->version == p->version);
  CHECK(back->model_version == p->model_version);
  CHECK(back->trainer == p->trainer);
  REQUIRE(back->policy.net().num_layers() == p->policy.net().num_layers());
  CHECK(back->policy.net().activation() == p->policy.net().activation());
  for (int l = 0; l < p->policy.net().num_layers(); ++l) {
    CHECK(back->policy.net().layers()[l].w == p->policy.net().layers()[l].w);
    CHECK(back->policy.net().layers()[l].b == p->policy.net().layers()[l].b);
  }
  CHECK(back->policy.log_std() == p->policy.log_std());
  CHECK(back->policy.obs_mean() == p->policy.obs_mean());
  CHECK(back->policy.obs_std() == p->policy.obs_std());
  CHECK(back->policy.centre() == p->policy.centre());
  CHECK(back->policy.half_range() == p->policy.half_range());
  REQUIRE(back->value.has_value() == p->value.has_value());
  if (p->value) CHECK(back->value->layers().back().w == p->value->layers().back().w);
  CHECK(back->sparse.coefficients() == p->sparse.coefficients());
  CHECK(back->sparse.feature_names() == p->sparse.feature_names());
  CHECK(back->sparse.Equations(config.action_names) == p->sparse.Equations(config.action_names));
  CHECK(back->sparse_error == p->sparse_error);
  CHECK(back->sparse_return == p->sparse_return);
  CHECK(back->policy_return == p->policy_return);
  CHECK(back->iterations == p->iterations);
  CHECK(back->surrogate_steps == p->surrogate_steps);
  CHECK(back->seconds == p->seconds);
  REQUIRE(back->history.size() == p->history.size());
  for (size_t i = 0; i < p->history.size(); ++i) {
    CHECK(back->history[i].policy_version == p->history[i].policy_version);
    CHECK(back->history[i].model_version == p->history[i].model_version);
    CHECK(back->history[i].surrogate_return == p->history[i].surrogate_return);
    CHECK(back->history[i].seconds == p->history[i].seconds);
    CHECK(back->history[i].surrogate_steps == p->history[i].surrogate_steps);
  }
  // The same actions, to the bit, from the network and from the sparse policy.
  for (const Transition& tr : Pendulum(20, 9)) {
    const Eigen::VectorXd ua = p->policy.Act(tr.x), ub = back->policy.Act(tr.x);
    CHECK(ua == ub);
    CHECK(p->sparse.Act(tr.x) == back->sparse.Act(tr.x));
  }

  // A record cut short, grown, of another layout or for another session is refused, naming
  // where.
  CHECK_THAT(
      Message([&] { store::DecodePolicy(bytes.substr(0, bytes.size() - 3), config, "f.bin"); }),
      Catch::Contains("f.bin"));
  CHECK_THAT(Message([&] { store::DecodePolicy(bytes + "x", config, "f.bin"); }),
             Catch::Contains("longer than its contents"));
  std::string other_layout = bytes;
  other_layout[0] = 9;
  CHECK_THAT(Message([&] { store::DecodePolicy(other_layout, config, "f.bin"); }),
             Catch::Contains("layout 9"));
  SessionConfig degree3 = config;
  degree3.agent.dyna.sparse.library.polynomial_degree = 3;
  CHECK_THAT(Message([&] { store::DecodePolicy(bytes, degree3, "f.bin"); }),
             Catch::Contains("the library has"));
  const SessionConfig mbrl = ParseSessionConfig(Config("sindy"), ConfigSource::kRequest);
  CHECK_THAT(Message([&] { store::DecodePolicy(bytes, mbrl, "f.bin"); }),
             Catch::Contains("agent.kind is mbrl"));
  // A restored session serves it: act answers with the stored policy's action.
  Session b("b", config, 1.0);
  SessionRestore state;
  state.policy = back;
  b.Restore(std::move(state));
  REQUIRE(b.policy() == back);
}

}  // namespace
TEST_CASE("agent.policy: its values are read, echoed, and refused by their paths",
          "[codec][dyna]") {
  const SessionConfig c = ParseSessionConfig(Config("dyna"), ConfigSource::kRequest);
  const DynaOptions& d = c.agent.dyna;
  CHECK(d.trainer.kind == PolicyTrainerOptions::Kind::kGradient);
  CHECK(d.trainer.policy.hidden == std::vector<int>{8});
  CHECK(d.trainer.policy.activation == Activation::kRelu);
  CHECK(d.trainer.rollout_length == 20);
  CHECK(d.start == DynaOptions::Start::kInitial);
  CHECK(d.train == DynaOptions::Train::kSync);
  CHECK(d.act == DynaOptions::ActMode::kGuided);
  CHECK(d.serve == DynaOptions::Serve::kSparse);
  CHECK(d.trainer.gradient.horizon == 10);
  // Terms without a degree: no polynomial part, as for the model's library.
  CHECK(!d.sparse.library.polynomial_degree);
  CHECK(d.sparse.library.terms == std::vector<std::string>{"sin_th", "thdot"});
  const json echo = SessionConfigToJson(c)["agent"]["policy"];
  CHECK(echo["sparse"]["library"]["polynomial_degree"].is_null());
  CHECK(echo["ppo"]["epochs"] == 30);  // the other trainer's defaults are echoed too

  json empty_library = Config("dyna");
  empty_library["agent"]["policy"]["sparse"]["library"] = json::object();
  CHECK(ParseSessionConfig(empty_library, ConfigSource::kRequest)
            .agent.dyna.sparse.library.polynomial_degree == 3);

  const auto refused = [](const json& policy_patch) {
    json c = Config("dyna");
    c["agent"]["policy"].merge_patch(policy_patch);
    return Message([&] { ParseSessionConfig(c, ConfigSource::kRequest); });
  };
  CHECK_THAT(refused({{"trainer", "ppo"}, {"ppo", {{"clip", 2}}}}),
             Catch::StartsWith("agent.policy.ppo.clip"));
  CHECK_THAT(refused({{"trainer", "x"}}),
             Catch::Equals("agent.policy.trainer must be ppo or gradient, got \"x\""));
  CHECK_THAT(refused({{"foo", 1}}), Catch::StartsWith("agent.policy.foo is not a known field"));
  CHECK_THAT(refused({{"rollout", {{"length", 0}}}}),
             Catch::StartsWith("agent.policy.rollout.length"));
  CHECK_THAT(refused({{"sparse", {{"library", {{"terms", {"u"}}}}}}}),
             Catch::StartsWith("agent.policy.sparse.library.terms[0]"));
  CHECK_THAT(refused({{"sparse", {{"library", {{"dropped", json::array()}}}}}}),
             Catch::StartsWith("agent.policy.sparse.library.dropped is not a known field"));
  CHECK_THAT(refused({{"hidden", {1024, 1024}}}), Catch::Contains("are supported"));
  json mbrl = Config("sindy");
  mbrl["agent"] = {{"kind", "mbrl"}, {"policy", json::object()}};
  CHECK_THAT(Message([&] { ParseSessionConfig(mbrl, ConfigSource::kRequest); }),
             Catch::StartsWith("agent.policy is not a known field"));
}

TEST_CASE("a dyna training is bounded by --max-train-cost; the defaults pass", "[codec][limits]") {
  json c = Config("sindy");
  c["agent"] = {{"kind", "dyna"}};
  const SessionConfig defaults = ParseSessionConfig(c, ConfigSource::kRequest);
  CHECK(TrainCost(defaults) > 1e11);
  CHECK_NOTHROW(CheckSessionLimits(defaults, SessionLimits{}));
  CHECK(TrainCost(ParseSessionConfig(Config("sindy"), ConfigSource::kRequest)) == 0);
  c["agent"]["policy"] = {{"steps_per_fit", 100000000}};
  const SessionConfig big = ParseSessionConfig(c, ConfigSource::kRequest);
  try {
    CheckSessionLimits(big, SessionLimits{});
    FAIL("accepted");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kResourceExhausted);
    CHECK_THAT(e.what(), Catch::StartsWith("agent.policy.steps_per_fit × ("));
    CHECK_THAT(e.what(), Catch::Contains("(--max-train-cost)"));
  }
}

TEST_CASE("a policy's report: shapes, weights, non-finite returns as null", "[codec][dyna]") {
  const SessionConfig config = ParseSessionConfig(Config("dyna"), ConfigSource::kRequest);
  PolicySnapshot s;
  s.version = 2;
  s.model_version = 5;
  s.trainer = "gradient";
  Rng rng(1);
  s.policy = Policy(3, config.u_low, config.u_high, config.agent.dyna.trainer.policy, &rng);
  s.iterations = 40;
  s.surrogate_steps = 1000;
  s.seconds = 0.5;
  s.history = {{1, 4, -12.5, 0.2, 500}, {2, 5, -std::numeric_limits<double>::infinity(), 0.3, 500}};
  const json r = PolicySnapshotToJson(s, config);
  CHECK(r["policy_version"] == 2);
  CHECK(r["model_version"] == 5);
  CHECK(r["architecture"] ==
        json({{"hidden", {8}}, {"activation", "relu"}, {"inputs", 3}, {"outputs", 1}}));
  CHECK(r["training"]["surrogate_return"].is_null());
  CHECK(r["training"]["history"][0]["surrogate_return"] == -12.5);
  CHECK(r["training"]["history"][1]["surrogate_return"].is_null());
  CHECK(r["sparse"].is_null());
  CHECK_FALSE(r.contains("weights"));
  const json w = PolicySnapshotToJson(s, config, true)["weights"];
  REQUIRE(w["layers"].size() == 2);
  CHECK(w["layers"][0]["w"].size() == 3);
  CHECK(w["layers"][0]["w"][0].size() == 8);
  CHECK(w["layers"][1]["b"].size() == 1);
  CHECK(w["half_range"] == json({4.0}));
  CHECK_FALSE(w.contains("value"));
  // Every number of the answer is finite, so it is valid JSON as dumped.
  CHECK(json::parse(r.dump()) == r);
}

}  // namespace sindyrl
