// The mass-matrix fit from running statistics (MassMatrixLearner's WindowStats over the form's
// distinct columns) against the fit from the window's rows (FitMassMatrix), on the cart-pole's
// and the cart-double-pendulum's own simulators, after windows that add and evict transitions:
// the same support and coefficients within 1e-9, every row solved from the statistics. Also
// through a session, whose refit of its configured window takes the statistics.

#include <catch2/catch.hpp>
#include <cmath>

#include "core/random.hpp"
#include "envs.hpp"
#include "learner/mass_matrix_learner.hpp"
#include "session/session.hpp"

using namespace sindyrl;

namespace {

struct System {
  std::string env;
  Mechanics mechanics;
  std::vector<AnglePair> angles;
  double threshold;
};

System Cartpole() {
  Mechanics m;
  m.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{2, 3}}};
  m.velocities = {1, 4};
  return {"cartpole", m, {AnglePair{2, 3}}, 0.08};
}

System CartDoublePendulum() {
  Mechanics m;
  m.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{2, 3}},
                   Coordinate{-1, AnglePair{4, 5}}};
  m.velocities = {1, 6, 7};
  return {"cart-double-pendulum", m, {AnglePair{2, 3}, AnglePair{4, 5}}, 0.05};
}

// docs/experiments.md's fit data: random states (every angle), uniform forces, one RK4 step.
std::vector<Transition> Random(const Environment& env, int n, double sigma, uint64_t seed) {
  Rng rng(seed);
  std::vector<Transition> out;
  for (int i = 0; i < n; ++i) {
    Eigen::VectorXd x(env.state_dim());
    if (env.name() == "cartpole") {
      x << rng.Uniform(-1, 1), rng.Uniform(-1.5, 1.5), rng.Uniform(-M_PI, M_PI), rng.Uniform(-5, 5);
    } else {
      x << rng.Uniform(-1, 1), rng.Uniform(-1.5, 1.5), rng.Uniform(-M_PI, M_PI),
          rng.Uniform(-M_PI, M_PI), rng.Uniform(-4, 4), rng.Uniform(-4, 4);
    }
    const double u = env.Clip(rng.Uniform(env.u_low(), env.u_high()));
    Transition t;
    t.x = env.Observe(x);
    t.u = Eigen::VectorXd::Constant(1, u);
    t.x_next = env.Observe(env.Step(x, u, 0.0));
    for (Eigen::Index k = 0; k < t.x.size(); ++k) {
      t.x(k) += sigma * rng.Normal();
      t.x_next(k) += sigma * rng.Normal();
    }
    t.t = i * env.dt();
    out.push_back(std::move(t));
  }
  return out;
}

SessionConfig Config(const Environment& env, const System& s, int64_t window) {
  SessionConfig c;
  c.state_names = env.observation_names();
  c.action_names = {"u"};
  c.dt = env.dt();
  c.u_low = Eigen::VectorXd::Constant(1, env.u_low());
  c.u_high = Eigen::VectorXd::Constant(1, env.u_high());
  c.angles = s.angles;
  c.model.form = ModelForm::kMassMatrix;
  c.model.mechanics = s.mechanics;
  c.model.derivative = DerivativeTarget::kMidpoint;
  c.model.stlsq.threshold = s.threshold;
  c.model.stlsq.alpha = 1e-5;
  c.buffer_capacity = 2 * window;
  c.refit = RefitOptions{0, window, 1, std::nullopt};
  CostTerm effort;
  effort.kind = CostTerm::Kind::kAction;
  effort.weight = 1.0;
  c.cost = Cost({effort});
  return c;
}

void CheckSameModel(const MassMatrixModel& stats, const MassMatrixModel& rows) {
  // Relative to each row's largest coefficient (an ls row is dense, with terms near 0).
  const auto rel = [](const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
    double worst = 0;
    for (Eigen::Index i = 0; i < b.rows(); ++i) {
      const double scale = b.row(i).cwiseAbs().maxCoeff();
      if (scale > 0) worst = std::max(worst, (a.row(i) - b.row(i)).cwiseAbs().maxCoeff() / scale);
    }
    return worst;
  };
  CHECK(
      ((stats.mass_coefficients().array() != 0) == (rows.mass_coefficients().array() != 0)).all());
  CHECK(((stats.coefficients().array() != 0) == (rows.coefficients().array() != 0)).all());
  CHECK(rel(stats.mass_coefficients(), rows.mass_coefficients()) <= 1e-9);
  CHECK(rel(stats.coefficients(), rows.coefficients()) <= 1e-9);
  CHECK(stats.fit().nonzero == rows.fit().nonzero);
}

}  // namespace

TEST_CASE("the mass-matrix fit from running statistics equals the fit from the rows",
          "[mass_matrix][mass_matrix_stats]") {
  const System s = GENERATE(Cartpole(), CartDoublePendulum());
  const double sigma = GENERATE(0.0, 1e-3);
  const double half_life = GENERATE(0.0, 300.0);  // 0: no forgetting
  const ModelKind kind = GENERATE(ModelKind::kSindy, ModelKind::kLs);
  CAPTURE(s.env, sigma, half_life, ModelKindName(kind));
  const auto env = MakeEnvironment(s.env);
  const int64_t window = s.env == "cartpole" ? 400 : 600;
  SessionConfig config = Config(*env, s, window);
  if (half_life > 0) config.refit.half_life = half_life;
  REQUIRE_FALSE(config.Validate());
  const auto basis =
      std::make_shared<const MassMatrixBasis>(s.mechanics, config.state_names, config.action_names);
  const FitRows rows = config.fit_rows(&basis->force());
  WindowStats stats = MassMatrixWindowStats(config, basis, rows);
  ReplayBuffer buffer(config.state_dim(), config.action_dim(), config.buffer_capacity);
  MassMatrixFitOptions o;
  o.kind = kind;
  o.stlsq = config.model.stlsq;
  o.ridge = config.model.ridge;

  // Batches of uneven sizes: the window fills, then slides by adding and evicting, past the
  // buffer's capacity too (which overwrites what the window had evicted).
  const std::vector<Transition> stream = Random(*env, static_cast<int>(5 * window), sigma, 3);
  size_t next = 0;
  int checked = 0, total_data_fits = 0;
  for (const int batch : {int(window), 1, 37, 120, int(window / 2), 7, int(window), 250, 3}) {
    stats.Retire(buffer, batch);
    for (int k = 0; k < batch; ++k) buffer.Push(stream[next++]);
    stats.Admit(buffer, batch);
    const TransitionBatch data = buffer.Recent(window);
    Eigen::MatrixXd points, y;
    rows.Points(data, &points, &y);
    Eigen::VectorXd weights;  // as the learner weighs its window: the newest row last
    if (half_life > 0) {
      weights.resize(data.rows());
      for (int i = 0; i < data.rows(); ++i) weights(i) = rows.Weight(data.rows() - 1 - i);
    }
    const auto want = FitMassMatrix(basis, points, data.u, y, weights, o);
    int data_fits = -1;
    const auto got = FitMassMatrixFromStats(basis, stats.stats(), stats.drift(), points, data.u, y,
                                            weights, o, &data_fits);
    CAPTURE(next, stats.drift());
    CheckSameModel(*got, *want);
    total_data_fits += data_fits;
    ++checked;
  }
  CHECK(checked == 9);
  // This data's rows are ill-conditioned by design (κ ~10⁶, rows the Gram rule refuses); one
  // final support (the cart-pole's with forgetting) is too, so one row fit goes to the data.
  CHECK(total_data_fits <= (kind == ModelKind::kLs ? 9 * 3 : 1));
  CHECK(stats.samples() == window);
}

TEST_CASE("a mass-matrix session refits its configured window from the statistics",
          "[mass_matrix][mass_matrix_stats]") {
  const System s = GENERATE(Cartpole(), CartDoublePendulum());
  CAPTURE(s.env);
  const auto env = MakeEnvironment(s.env);
  const int64_t window = s.env == "cartpole" ? 400 : 600;
  const SessionConfig config = Config(*env, s, window);
  Session session("s", config, 0.0);
  const std::vector<Transition> stream = Random(*env, static_cast<int>(3 * window), 0.0, 5);
  for (size_t at = 0; at < stream.size(); at += 100) {
    const std::vector<Transition> batch(stream.begin() + static_cast<long>(at),
                                        stream.begin() + static_cast<long>(at + 100));
    session.AddTransitions(batch, std::vector<bool>(batch.size(), true));
  }
  const SnapshotPtr fitted = session.Refit();
  REQUIRE(fitted->mass_matrix());
  const auto basis =
      std::make_shared<const MassMatrixBasis>(s.mechanics, config.state_names, config.action_names);
  const std::vector<Transition> last(stream.end() - window, stream.end());
  TransitionBatch data;
  data.x.resize(window, config.state_dim());
  data.u.resize(window, 1);
  data.x_next.resize(window, config.state_dim());
  data.t.resize(window);
  for (int64_t i = 0; i < window; ++i) {
    const Transition& t = last[static_cast<size_t>(i)];
    data.x.row(i) = t.x.transpose();
    data.u.row(i) = t.u.transpose();
    data.x_next.row(i) = t.x_next.transpose();
    data.t(i) = t.t;
  }
  Eigen::MatrixXd points, y;
  config.fit_rows(&basis->force()).Points(data, &points, &y);
  MassMatrixFitOptions o;
  o.stlsq = config.model.stlsq;
  CheckSameModel(*fitted->mass_matrix(), *FitMassMatrix(basis, points, data.u, y, {}, o));
  // Another window is fitted from its rows, as before.
  CHECK(session.Refit(window - 1)->mass_matrix()->fit().samples == window - 1);

  // A restored session rebuilds the statistics from its stored transitions and keeps them in
  // step with the pushes that follow.
  Session restored("s", config, 0.0);
  SessionRestore state;
  const TransitionPage page = session.ReadTransitions(0, config.buffer_capacity);
  for (const Transition& t : page.transitions) {
    for (const Eigen::VectorXd* v : {&t.x, &t.u, &t.x_next}) {
      state.rows.insert(state.rows.end(), v->data(), v->data() + v->size());
    }
    state.rows.push_back(t.t);
  }
  state.total_pushed = page.total_pushed;
  state.history = session.history();
  restored.Restore(std::move(state));
  CheckSameModel(*restored.Refit()->mass_matrix(), *fitted->mass_matrix());
  const std::vector<Transition> more = Random(*env, 50, 0.0, 6);
  for (Session* s2 : {&session, &restored}) {
    s2->AddTransitions(more, std::vector<bool>(more.size(), true));
  }
  CheckSameModel(*restored.Refit()->mass_matrix(), *session.Refit()->mass_matrix());
}
