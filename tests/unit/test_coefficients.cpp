// Coefficients that read as physics and how sure they are: derivative targets, the angle
// identity, forgetting, and ensembles (against the NumPy transcription of PySINDy's
// EnsembleOptimizer, tests/reference/ensemble_cases.json).

#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "core/random.hpp"
#include "learner/sparse_learner.hpp"
#include "optimizer/ensemble.hpp"
#include "replay/fit_rows.hpp"
#include "replay/window_stats.hpp"
#include "session/session.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;
using test::MaxScaledDiff;
using test::ToMatrix;

constexpr double kFixtureTol = 1e-9;

// The true pendulum (g 9.81, b 0.1), RK4 with 4 substeps per dt = 0.05, observed as
// (cos θ, sin θ, θ̇) with noise σ, under uniform random actions; episodes started round the
// circle.
std::vector<Transition> Pendulum(int episodes, int steps, double sigma, uint64_t seed) {
  Rng rng(seed);
  const auto f = [](const Eigen::Vector2d& s, double u) {
    return Eigen::Vector2d(s(1), -0.1 * s(1) - 9.81 * std::sin(s(0)) + u);
  };
  const auto observe = [&](const Eigen::Vector2d& s) {
    Eigen::VectorXd o(3);
    o << std::cos(s(0)), std::sin(s(0)), s(1);
    if (sigma > 0) {
      for (Eigen::Index i = 0; i < 3; ++i) o(i) += rng.Normal(0.0, sigma);
    }
    return o;
  };
  std::vector<Transition> out;
  for (int e = 0; e < episodes; ++e) {
    Eigen::Vector2d s(rng.Uniform(-M_PI, M_PI), rng.Uniform(-2.0, 2.0));
    Eigen::VectorXd obs = observe(s);
    for (int k = 0; k < steps; ++k) {
      const double u = rng.Uniform(-4.0, 4.0);
      const double h = 0.05 / 4;
      for (int j = 0; j < 4; ++j) {
        const Eigen::Vector2d k1 = f(s, u), k2 = f(s + 0.5 * h * k1, u),
                              k3 = f(s + 0.5 * h * k2, u), k4 = f(s + h * k3, u);
        s += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      }
      Transition tr;
      tr.x = obs;
      tr.u = Eigen::VectorXd::Constant(1, u);
      obs = observe(s);
      tr.x_next = obs;
      tr.t = 0.05 * (e * steps + k);
      out.push_back(tr);
    }
  }
  return out;
}

SessionConfig PendulumConfig(DerivativeTarget target, std::optional<AngleIdentities> identities) {
  SessionConfig c;
  c.state_names = {"cos_th", "sin_th", "thdot"};
  c.action_names = {"u"};
  c.dt = 0.05;
  c.u_low = Eigen::VectorXd::Constant(1, -4.0);
  c.u_high = Eigen::VectorXd::Constant(1, 4.0);
  c.angles = {AnglePair{0, 1}};
  c.model.derivative = target;
  c.model.library.polynomial_degree = 2;
  c.model.library.angle_identities = identities;
  c.model.stlsq.threshold = target == DerivativeTarget::kDiscrete ? 0.0025 : 0.05;
  c.model.stlsq.alpha = 1e-4;
  c.buffer_capacity = 1000;
  c.refit.every = 0;
  c.refit.window = 0;
  CostTerm angle;
  angle.kind = CostTerm::Kind::kAngle;
  angle.index = 0;
  angle.sin_index = 1;
  angle.target = M_PI;
  c.cost = Cost({angle});
  return c;
}

// The nonzero terms of row i, by feature name.
std::set<std::string> Terms(const SparseModel& m, int i) {
  std::set<std::string> out;
  for (Eigen::Index j = 0; j < m.coefficients().cols(); ++j) {
    if (m.coefficients()(i, j) != 0.0) out.insert(m.features()[static_cast<size_t>(j)]);
  }
  return out;
}

double Coefficient(const SparseModel& m, int i, const std::string& feature) {
  const auto it = std::find(m.features().begin(), m.features().end(), feature);
  REQUIRE(it != m.features().end());
  return m.coefficients()(i, it - m.features().begin());
}

TEST_CASE("midpoint targets recover the pendulum's physics exactly from clean data",
          "[targets][physics]") {
  const auto identities = GENERATE(AngleIdentities::kReduce, AngleIdentities::kKeep);
  CAPTURE(AngleIdentitiesName(identities));
  Session s("s", PendulumConfig(DerivativeTarget::kMidpoint, identities), 0.0);
  s.AddTransitions(Pendulum(6, 50, 0.0, 7), {});
  const SparseModel& m = *s.Refit()->sparse();
  INFO(m.equations()[0] << "\n" << m.equations()[1] << "\n" << m.equations()[2]);
  CHECK(Terms(m, 0) == std::set<std::string>{"sin_th thdot"});
  CHECK(Terms(m, 1) == std::set<std::string>{"cos_th thdot"});
  CHECK(Terms(m, 2) == std::set<std::string>{"sin_th", "thdot", "u"});
  CHECK(-Coefficient(m, 2, "sin_th") == Approx(9.81).epsilon(0.005));
  CHECK(-Coefficient(m, 2, "thdot") == Approx(0.1).margin(0.002));
  CHECK(Coefficient(m, 2, "u") == Approx(1.0).margin(0.01));
  CHECK(Coefficient(m, 0, "sin_th thdot") == Approx(-1.0).margin(0.01));
}

TEST_CASE("forward targets carry the O(dt) bias the midpoint removes", "[targets][physics]") {
  Session s("s", PendulumConfig(DerivativeTarget::kForward, AngleIdentities::kReduce), 0.0);
  s.AddTransitions(Pendulum(6, 50, 0.0, 7), {});
  const SparseModel& m = *s.Refit()->sparse();
  // Half a step of d/dt(−g·sin θ) = −g·cos θ·θ̇: −(g·dt/2)·cos θ·θ̇ ≈ −0.245 cos_th thdot.
  CHECK(Coefficient(m, 2, "cos_th thdot") == Approx(-0.245).margin(0.02));
}

TEST_CASE("discrete targets fit the map and print PySINDy's discrete lines", "[targets]") {
  Session s("s", PendulumConfig(DerivativeTarget::kDiscrete, AngleIdentities::kReduce), 0.0);
  s.AddTransitions(Pendulum(6, 50, 0.0, 7), {});
  const SnapshotPtr snap = s.Refit();
  const SparseModel& m = *snap->sparse();
  CHECK(m.time() == ModelTime::kDiscrete);
  // Per step: θ̇[k+1] ≈ θ̇[k] − dt·g·sin θ[k] − dt·b·θ̇[k] + dt·u[k].
  CHECK(Coefficient(m, 2, "thdot") == Approx(1.0 - 0.05 * 0.1).margin(0.002));
  CHECK(Coefficient(m, 2, "sin_th") / -0.05 == Approx(9.81).epsilon(0.01));
  CHECK(Coefficient(m, 2, "u") == Approx(0.05).margin(0.001));
  INFO(m.equations()[2]);
  CHECK(m.equations()[2].rfind("(thdot)[k+1] = -0.48", 0) == 0);
  CHECK(m.equations()[2].find(" sin_th[k] +  0.995 thdot[k] +  0.050 u[k] + ") !=
        std::string::npos);
  CHECK(m.equations()[1].find("cos_th[k] thdot[k]") != std::string::npos);
  // The features themselves keep their plain names, as PySINDy's get_feature_names().
  CHECK(m.features()[3] == "thdot");
  // A rollout iterates the map: one step is the model's next state, not x + dt·f.
  Eigen::MatrixXd u(1, 1);
  u << 0.5;
  const Eigen::VectorXd x0 = s.ReadTransitions(0, 1).transitions[0].x;
  const Eigen::MatrixXd states = s.Predict(x0, u, 0.0);
  Eigen::MatrixXd next;
  ModelScratch scratch;
  m.Derivative(x0.transpose(), u, 0.0, &next, &scratch);
  Eigen::RowVectorXd projected = next.row(0);
  projected.head(2) /= projected.head(2).norm();
  CHECK(MaxScaledDiff(states.row(1), projected) < 1e-12);
}

TEST_CASE("the angle identity leaves out m·s^k when m·s^(k−2) and m·c²·s^(k−2) are there",
          "[library][angles]") {
  LibraryOptions lib;
  const Names vars = {"c", "s", "w", "u"};
  const std::vector<AnglePair> pair = {AnglePair{0, 1}};
  lib.polynomial_degree = 2;
  CHECK(FeatureLibrary(lib, vars, pair).dropped() == Names{"s^2"});
  lib.polynomial_degree = 3;
  // s^2 (1, c^2), c s^2 (c, c^3), s^3 (s, c^2 s), s^2 w (w, c^2 w), s^2 u (u, c^2 u).
  CHECK(FeatureLibrary(lib, vars, pair).dropped() ==
        Names{"s^2", "c s^2", "s^3", "s^2 w", "s^2 u"});
  lib.include_bias = false;  // no 1: s^2 has no m·s^0 neighbour and stays
  CHECK(FeatureLibrary(lib, vars, pair).dropped() == Names{"c s^2", "s^3", "s^2 w", "s^2 u"});
  lib.include_bias = true;
  lib.angle_identities = AngleIdentities::kKeep;
  CHECK(FeatureLibrary(lib, vars, pair).dropped().empty());
  lib.angle_identities.reset();
  CHECK(FeatureLibrary(lib, vars).dropped().empty());  // no pair: PySINDy's library
  // Explicit monomials count as library monomials; products with sin() or cos() do not.
  LibraryOptions terms;
  terms.terms = {"1", "c^2", "s^2", "sin(w)*s^2"};
  CHECK(FeatureLibrary(terms, vars, pair).dropped() == Names{"s^2"});
}

TEST_CASE("forgetting weighs a row 2^(-age/h), the same in the statistics and on the data",
          "[forgetting][gram]") {
  const std::vector<Transition> data = Pendulum(8, 50, 0.01, 3);
  SessionConfig exact = PendulumConfig(DerivativeTarget::kMidpoint, AngleIdentities::kReduce);
  exact.refit.window = 150;
  exact.refit.half_life = 40.0;
  exact.buffer_capacity = 200;
  SessionConfig gram = exact;
  // Coarse degree 1 keeps the Gram rule on (degree 2 on the circle is ill-conditioned).
  exact.model.library.polynomial_degree = 1;
  gram.model.library.polynomial_degree = 1;
  SparseLearner learner(gram);
  const FitRows& rows = gram.fit_rows(learner.library());
  ReplayBuffer buffer(3, 1, 200);
  WindowStats stats(rows, 3, 150, 200);
  for (size_t i = 0; i < data.size(); i += 13) {
    const size_t end = std::min(data.size(), i + 13);
    stats.Retire(buffer, static_cast<int64_t>(end - i));
    for (size_t k = i; k < end; ++k) buffer.Push(data[k]);
    stats.Admit(buffer, static_cast<int64_t>(end - i));
  }
  // The statistics equal Σ w θθᵀ over the window, w = 2^(−age/40).
  const TransitionBatch window = buffer.Recent(150);
  Eigen::MatrixXd theta, y;
  rows.Build(window, &theta, &y);
  Eigen::VectorXd w(theta.rows());
  for (Eigen::Index i = 0; i < w.size(); ++i) w(i) = std::exp2(-(w.size() - 1 - i) / 40.0);
  const Eigen::MatrixXd gram_direct = theta.transpose() * w.asDiagonal() * theta;
  const Eigen::MatrixXd cross_direct = theta.transpose() * w.asDiagonal() * y;
  CHECK(MaxScaledDiff(stats.stats().gram, gram_direct) < 1e-10);
  CHECK(MaxScaledDiff(stats.stats().cross, cross_direct) < 1e-10);
  // And a session's refit from the statistics equals the exact weighted fit on the window.
  Session s("s", gram, 0.0);
  for (size_t i = 0; i < data.size(); i += 13) {
    s.AddTransitions(std::vector<Transition>(
                         data.begin() + static_cast<std::ptrdiff_t>(i),
                         data.begin() + static_cast<std::ptrdiff_t>(std::min(data.size(), i + 13))),
                     {});
  }
  const FitResult from_stats = s.Refit()->sparse()->fit();
  Eigen::MatrixXd wtheta, wy;
  rows.BuildWeighted(window, &wtheta, &wy);
  const FitResult direct = FitStlsq(wtheta, wy, gram.model.stlsq);
  CHECK(MaxScaledDiff(from_stats.coefficients, direct.coefficients) < 1e-9);
  CHECK(from_stats.support == direct.support);
}

TEST_CASE("a half-life follows a change faster than a hard window of the same length",
          "[forgetting]") {
  // ṗ = v, v̇ = −k·p − 0.2·v + u with k jumping from 1 to 3 at step 200: the steps after the
  // jump until each fit's stiffness is past the middle, 2.
  SessionConfig c;
  c.state_names = {"p", "v"};
  c.action_names = {"u"};
  c.dt = 0.05;
  c.u_low = Eigen::VectorXd::Constant(1, -4.0);
  c.u_high = Eigen::VectorXd::Constant(1, 4.0);
  c.model.library.polynomial_degree = 1;
  c.model.derivative = DerivativeTarget::kMidpoint;
  c.model.stlsq.threshold = 0.05;
  c.model.stlsq.alpha = 1e-6;
  c.refit.every = 0;
  c.refit.window = 200;
  CostTerm p;
  p.index = 0;
  c.cost = Cost({p});
  SessionConfig forgetting = c;
  forgetting.refit.half_life = 30.0;
  Rng rng(5);
  Session hard("h", c, 0.0), soft("s", forgetting, 0.0);
  const auto stiffness_of = [](Session& s) {
    const SparseModel& m = *s.Refit()->sparse();
    return -Coefficient(m, 1, "p");
  };
  int hard_past = -1, soft_past = -1;
  Eigen::Vector2d x(0.5, 0.0);
  for (int k = 0; k < 400; ++k) {
    const double stiffness = k < 200 ? 1.0 : 3.0;
    const double u = rng.Uniform(-4, 4);
    Transition tr;
    tr.x = x;
    tr.u = Eigen::VectorXd::Constant(1, u);
    for (int j = 0; j < 20; ++j) {  // fine Euler substeps: the truth, not the model
      x += 0.05 / 20 * Eigen::Vector2d(x(1), -stiffness * x(0) + u - 0.2 * x(1));
    }
    tr.x_next = x;
    hard.AddTransitions({tr}, {});
    soft.AddTransitions({tr}, {});
    if (k >= 200 && k % 5 == 0) {
      if (hard_past < 0 && stiffness_of(hard) > 2.0) hard_past = k - 200;
      if (soft_past < 0 && stiffness_of(soft) > 2.0) soft_past = k - 200;
    }
  }
  CAPTURE(hard_past, soft_past);
  REQUIRE(hard_past > 0);
  REQUIRE(soft_past > 0);
  // Here the hard window passes the middle 45 steps after the jump (rows far from p = 0 weigh
  // more in the regression than a share of the window); forgetting with a half-life of 30 in
  // well under two thirds of that.
  CHECK(hard_past >= 30);
  CHECK(soft_past < 0.6 * hard_past);
}

TEST_CASE("ensembles match PySINDy's EnsembleOptimizer on every fixture", "[ensemble][reference]") {
  const auto fixture = test::LoadFixture("ensemble_cases.json");
  REQUIRE(fixture["cases"].size() >= 4);
  for (const auto& c : fixture["cases"]) {
    const std::string name = c["name"];
    SECTION(name) {
      SessionConfig config;
      config.state_names = c["state_names"].get<Names>();
      config.action_names = c["action_names"].get<Names>();
      config.dt = c["dt"];
      for (const auto& a : c["angles"]) config.angles.push_back(AnglePair{a[0], a[1]});
      config.model.derivative = *ParseDerivativeTarget(c["derivative"].get<std::string>());
      config.model.library.polynomial_degree = 2;
      config.model.library.angle_identities = AngleIdentities::kKeep;
      FeatureLibrary library(config.model.library, config.variable_names(), config.angles);
      const FitRows rows = config.fit_rows(&library);
      TransitionBatch batch;
      const auto& tr = c["transitions"];
      const auto n = static_cast<Eigen::Index>(tr.size());
      batch.x.resize(n, config.state_dim());
      batch.u.resize(n, config.action_dim());
      batch.x_next.resize(n, config.state_dim());
      for (Eigen::Index i = 0; i < n; ++i) {
        batch.x.row(i) = test::ToVector(tr[i]["x"]).transpose();
        batch.u.row(i) = test::ToVector(tr[i]["u"]).transpose();
        batch.x_next.row(i) = test::ToVector(tr[i]["x_next"]).transpose();
      }
      Eigen::MatrixXd theta, y;
      rows.Build(batch, &theta, &y);

      EnsembleOptions e;
      e.n_models = c["ensemble"]["n_models"];
      e.replace = c["ensemble"]["replace"];
      e.library_ensemble = c["ensemble"]["library_ensemble"];
      e.aggregate = *ParseEnsembleAggregate(c["ensemble"]["aggregate"].get<std::string>());
      EnsembleDraws draws;
      draws.rows = c["draws"]["rows"].get<std::vector<std::vector<int64_t>>>();
      draws.features = c["draws"]["features"].get<std::vector<std::vector<int>>>();
      const bool ls = c["kind"] == "ls";
      StlsqOptions stlsq;
      RidgeOptions ridge;
      if (ls) {
        ridge.alpha = c["optimizer"]["alpha"];
      } else {
        stlsq.threshold = c["optimizer"]["threshold"];
        stlsq.alpha = c["optimizer"]["alpha"];
      }
      Rng rng(1);
      const EnsembleFit fit = FitEnsemble(
          theta, y, e,
          [&](const Eigen::MatrixXd& t, const Eigen::MatrixXd& yy) {
            return ls ? FitRidge(t, yy, ridge) : FitStlsq(t, yy, stlsq);
          },
          &rng, &draws);
      const auto& expected = c["expected"];
      REQUIRE(fit.members.size() == expected["members"].size());
      for (size_t m = 0; m < fit.members.size(); ++m) {
        CAPTURE(m);
        const Eigen::MatrixXd want = ToMatrix(expected["members"][m]);
        CHECK(MaxScaledDiff(fit.members[m], want) <= kFixtureTol);
        CHECK((fit.members[m].array() == 0.0).matrix() == (want.array() == 0.0).matrix());
      }
      CHECK(MaxScaledDiff(fit.aggregate.coefficients, ToMatrix(expected["coefficients"])) <=
            kFixtureTol);
      CHECK(MaxScaledDiff(fit.coefficients_std, ToMatrix(expected["coefficients_std"])) <=
            kFixtureTol);
      CHECK(fit.inclusion == ToMatrix(expected["inclusion_probability"]));
    }
  }
}

TEST_CASE("an ensemble's own draws: seeded, within the data, PySINDy's subset sizes",
          "[ensemble]") {
  const Eigen::MatrixXd theta = Eigen::MatrixXd::Random(50, 6);
  const Eigen::MatrixXd y = theta * Eigen::MatrixXd::Random(6, 2);
  const auto base = [](const Eigen::MatrixXd& t, const Eigen::MatrixXd& yy) {
    return FitRidge(t, yy, RidgeOptions{});
  };
  EnsembleOptions e;
  e.n_models = 5;
  Rng a(9), b(9);
  const EnsembleFit fa = FitEnsemble(theta, y, e, base, &a);
  const EnsembleFit fb = FitEnsemble(theta, y, e, base, &b);
  CHECK(fa.draws.rows == fb.draws.rows);
  CHECK(fa.aggregate.coefficients == fb.aggregate.coefficients);
  for (const auto& r : fa.draws.rows) CHECK(r.size() == 50);  // n with replacement
  e.replace = false;
  e.library_ensemble = true;
  e.n_candidates_to_drop = 2;
  const EnsembleFit fc = FitEnsemble(theta, y, e, base, &a);
  for (size_t m = 0; m < fc.draws.rows.size(); ++m) {
    CHECK(fc.draws.rows[m].size() == 30);  // ⌊0.6·n⌋ without replacement
    CHECK(std::set<int64_t>(fc.draws.rows[m].begin(), fc.draws.rows[m].end()).size() == 30);
    CHECK(fc.draws.features[m].size() == 4);
    // A dropped feature's coefficients are zero.
    for (int j = 0; j < 6; ++j) {
      if (std::find(fc.draws.features[m].begin(), fc.draws.features[m].end(), j) ==
          fc.draws.features[m].end()) {
        CHECK(fc.members[m].col(j).isZero());
      }
    }
  }
  // Given draws that do not fit are refused, naming the member.
  EnsembleDraws bad;
  bad.rows = std::vector<std::vector<int64_t>>(5, {0, 1, 50});
  CHECK_THAT(test::InvalidMessage([&] { FitEnsemble(theta, y, e, base, &a, &bad); }),
             Catch::StartsWith("ensemble.rows[0] holds row 50"));
  bad.rows = {{0}};
  CHECK_THAT(test::InvalidMessage([&] { FitEnsemble(theta, y, e, base, &a, &bad); }),
             Catch::Contains("lists 1 members"));
}

TEST_CASE("an ensemble session serves the aggregate and plans through its members",
          "[ensemble][session]") {
  SessionConfig c = PendulumConfig(DerivativeTarget::kMidpoint, AngleIdentities::kReduce);
  c.model.ensemble.emplace();
  c.model.ensemble->n_models = 8;
  c.planner.population = 64;
  c.planner.horizon = 10;
  const auto mode = GENERATE(Uncertainty::kAggregate, Uncertainty::kTsInf, Uncertainty::kTs1,
                             Uncertainty::kMeanStd);
  CAPTURE(UncertaintyName(mode));
  c.planner.uncertainty = mode;
  c.planner.particles = 8;
  Session s("s", c, 0.0);
  s.AddTransitions(Pendulum(4, 50, 0.01, 21), {});
  const SnapshotPtr snap = s.Refit();
  const SparseModel& m = *snap->sparse();
  REQUIRE(m.ensemble_size() == 8);
  // The served coefficients are the members' median.
  std::vector<Eigen::MatrixXd> members;
  for (int k = 0; k < 8; ++k) members.push_back(m.sparse_member(k).coefficients());
  Eigen::MatrixXd center, stddev, inclusion;
  SummarizeMembers(members, EnsembleAggregate::kMedian, &center, &stddev, &inclusion);
  CHECK(center == m.coefficients());
  // The true terms are in (nearly) every member.
  const auto col = [&](const std::string& f) {
    return std::find(m.features().begin(), m.features().end(), f) - m.features().begin();
  };
  CHECK(inclusion(2, col("sin_th")) == 1.0);
  CHECK(inclusion(2, col("u")) == 1.0);
  const ActResult a = s.Act(s.ReadTransitions(0, 1).transitions[0].x, 0.0, ActOptions{});
  CHECK(a.source == "planner");
  CHECK(a.u(0) >= -4.0);
  CHECK(a.u(0) <= 4.0);
  // The same seed and data give the same plan: a second session answers the same.
  Session twin("t", c, 0.0);
  twin.AddTransitions(Pendulum(4, 50, 0.01, 21), {});
  twin.Refit();
  CHECK(twin.Act(s.ReadTransitions(0, 1).transitions[0].x, 0.0, ActOptions{}).u == a.u);
}

}  // namespace
}  // namespace sindyrl
