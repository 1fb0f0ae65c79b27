// Policies learned in a model: the policy's forward and backward passes, the batched step, and
// the trainers against known answers (the LQR gain of a linear-quadratic problem, a pendulum
// whose return must rise), seeded and reproducible.

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <sstream>
#include <tuple>

#include "control/lqr.hpp"
#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "model/sparse_model.hpp"
#include "policy/gradient_trainer.hpp"
#include "policy/policy.hpp"
#include "policy/ppo_trainer.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;

std::shared_ptr<const SparseModel> MakeModel(int degree, const Names& states, const Names& actions,
                                             const std::vector<std::pair<int, std::string>>& terms,
                                             const std::vector<double>& values) {
  Names vars = states;
  vars.insert(vars.end(), actions.begin(), actions.end());
  LibraryOptions lib;
  lib.polynomial_degree = degree;
  FeatureLibrary library(lib, vars);
  const Names names = library.names();
  FitResult fit;
  fit.coefficients =
      Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(states.size()), library.size());
  for (size_t i = 0; i < terms.size(); ++i) {
    const auto col = std::find(names.begin(), names.end(), terms[i].second) - names.begin();
    REQUIRE(col < library.size());
    fit.coefficients(terms[i].first, col) = values[i];
  }
  fit.support = (fit.coefficients.array() != 0.0).matrix();
  fit.nonzero = static_cast<int>(fit.support.count());
  fit.rmse = Eigen::VectorXd::Zero(fit.coefficients.rows());
  return std::make_shared<const SparseModel>(ModelKind::kSindy, std::move(library),
                                             static_cast<int>(states.size()),
                                             static_cast<int>(actions.size()), std::move(fit));
}

CostTerm MakeTerm(CostTerm::Kind kind, int index, double weight) {
  CostTerm t;
  t.kind = kind;
  t.index = index;
  t.weight = weight;
  return t;
}

// ṗ = v, v̇ = 0.3·p + u: an unstable double integrator.
std::shared_ptr<const SparseModel> LinearModel() {
  return MakeModel(1, {"p", "v"}, {"u"}, {{0, "v"}, {1, "p"}, {1, "u"}}, {1.0, 0.3, 1.0});
}

ControlProblem LinearProblem(double u_max) {
  ControlProblem problem;
  problem.dt = 0.1;
  problem.u_low = Eigen::VectorXd::Constant(1, -u_max);
  problem.u_high = Eigen::VectorXd::Constant(1, u_max);
  problem.cost =
      Cost({MakeTerm(CostTerm::Kind::kState, 0, 1.0), MakeTerm(CostTerm::Kind::kState, 1, 0.1),
            MakeTerm(CostTerm::Kind::kAction, 0, 0.1)});
  return problem;
}

// Pendulum-v1's dynamics in (cos θ, sin θ, θ̇), θ = 0 upright: θ̈ = 3g/(2l)·sin θ + 3/(ml²)·u.
std::shared_ptr<const SparseModel> PendulumModel() {
  return MakeModel(2, {"c", "s", "w"}, {"u"}, {{0, "s w"}, {1, "c w"}, {2, "s"}, {2, "u"}},
                   {-1.0, 1.0, 15.0, 3.0});
}

// Its cost θ² + 0.1·θ̇² + 0.001·u², u in [−2, 2], dt 0.05.
ControlProblem PendulumProblem() {
  ControlProblem problem;
  problem.dt = 0.05;
  problem.u_low = Eigen::VectorXd::Constant(1, -2.0);
  problem.u_high = Eigen::VectorXd::Constant(1, 2.0);
  problem.angles = {AnglePair{0, 1}};
  CostTerm angle = MakeTerm(CostTerm::Kind::kAngle, 0, 1.0);
  angle.sin_index = 1;
  problem.cost = Cost({angle, MakeTerm(CostTerm::Kind::kState, 2, 0.1),
                       MakeTerm(CostTerm::Kind::kAction, 0, 0.001)});
  return problem;
}

// n states θ ~ U(−π, π), θ̇ ~ U(−1, 1) as (cos θ, sin θ, θ̇).
Eigen::MatrixXd PendulumStarts(int n, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd x(n, 3);
  for (int i = 0; i < n; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI);
    x.row(i) << std::cos(th), std::sin(th), rng.Uniform(-1.0, 1.0);
  }
  return x;
}

Eigen::MatrixXd UniformStarts(int n, int dim, double half, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd x(n, dim);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < dim; ++j) x(i, j) = rng.Uniform(-half, half);
  }
  return x;
}

}  // namespace

TEST_CASE("policy: the mean is the bounds' centre plus half-range times the network", "[policy]") {
  Rng rng(1);
  const Eigen::Vector2d low(-1.0, 0.0), high(3.0, 1.0);
  PolicyOptions options;
  options.hidden = {5};
  options.output_scale = 1.0;
  Policy policy(3, low, high, options, &rng);
  REQUIRE(policy.net().activation() == Activation::kTanh);
  REQUIRE(policy.net().sizes() == std::vector<int>{3, 5, 2});
  CHECK(policy.centre()(0) == 1.0);
  CHECK(policy.half_range()(0) == 2.0);
  policy.SetObservationFilter(Eigen::RowVector3d(0.5, -1.0, 2.0),
                              Eigen::RowVector3d(2.0, 1.0, 4.0));

  const Eigen::MatrixXd x = UniformStarts(7, 3, 3.0, 2);
  PolicyWorkspace ws;
  const Eigen::MatrixXd mean = policy.Mean(x, &ws);
  MlpWorkspace net_ws;
  const Eigen::MatrixXd z =
      (x.rowwise() - policy.obs_mean()).array().rowwise() / policy.obs_std().array();
  const Eigen::MatrixXd y = policy.net().Forward(z, &net_ws);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    for (int j = 0; j < 2; ++j) {
      CHECK(mean(r, j) == Approx(policy.centre()(j) + policy.half_range()(j) * y(r, j)));
    }
  }
  Eigen::MatrixXd u;
  policy.Act(x, &u, &ws);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    for (int j = 0; j < 2; ++j) CHECK(u(r, j) == std::clamp(mean(r, j), low(j), high(j)));
    // Within rounding only: a batch's GEMM sums in another order than one row's product, so
    // a row's last bits depend on the batch it is in; the single-state act has the one-row
    // batch's bits (the next test).
    const Eigen::VectorXd single = policy.Act(Eigen::VectorXd(x.row(r).transpose()));
    CHECK((single - u.row(r).transpose()).norm() <= 1e-14);
  }
  CHECK(policy.ActionStd()(0) == Approx(2.0));
}

TEST_CASE("policy: rebuilt from its stored parts, it acts bit for bit as the original",
          "[policy]") {
  Rng rng(4);
  const Eigen::Vector2d low(-1.0, 0.0), high(3.0, 1.0);
  PolicyOptions options;
  options.hidden = {5, 4};
  Policy policy(3, low, high, options, &rng);
  policy.SetObservationFilter(Eigen::RowVector3d(0.5, -1.0, 2.0),
                              Eigen::RowVector3d(2.0, 1.0, 4.0));
  (*policy.mutable_log_std())(1) = -0.7;

  const Mlp net(MlpParameters(policy.net().layers()), policy.net().activation());
  const Policy back(net, policy.u_low(), policy.u_high(), policy.log_std(), policy.obs_mean(),
                    policy.obs_std());
  CHECK(back.centre() == policy.centre());
  CHECK(back.half_range() == policy.half_range());
  CHECK(back.ActionStd() == policy.ActionStd());
  const Eigen::MatrixXd x = UniformStarts(9, 3, 3.0, 5);
  Eigen::MatrixXd ua, ub;
  PolicyWorkspace wa, wb;
  policy.Act(x, &ua, &wa);
  back.Act(x, &ub, &wb);
  CHECK(ua == ub);

  // Parts that do not fit are refused.
  MlpParameters broken = policy.net().layers();
  broken[1].w.resize(3, 4);  // reads 3, the layer before gives 5
  CHECK_THROWS_AS(Mlp(broken, Activation::kTanh), Error);
  CHECK_THROWS_AS(Mlp(MlpParameters{}, Activation::kTanh), Error);
  CHECK_THROWS_AS(Policy(net, Eigen::VectorXd::Zero(3), Eigen::VectorXd::Ones(3),
                         Eigen::RowVectorXd::Zero(3), policy.obs_mean(), policy.obs_std()),
                  Error);
  CHECK_THROWS_AS(Policy(net, low, high, policy.log_std(), policy.obs_mean(),
                         Eigen::RowVector3d(1.0, 0.0, 1.0)),
                  Error);
}

TEST_CASE("policy: the single-state act has the one-row batch's bits", "[policy]") {
  const Activation activation = GENERATE(Activation::kTanh, Activation::kRelu);
  CAPTURE(ActivationName(activation));
  Rng rng(11);
  PolicyOptions options;  // [64, 64], what act serves by default
  options.activation = activation;
  options.output_scale = 1.0;
  const Eigen::Vector2d low(-2.0, -0.5), high(2.0, 1.5);
  Policy policy(3, low, high, options, &rng);
  policy.mutable_net()->mutable_layers()->back().w *= 5.0;  // |y| > 1 somewhere: clipped means
  policy.SetObservationFilter(Eigen::RowVector3d(0.1, -0.2, 0.3),
                              Eigen::RowVector3d(0.7, 1.3, 2.9));
  const Eigen::MatrixXd x = UniformStarts(500, 3, 4.0, 12);
  // A workspace that has seen a larger batch keeps its rows (views of the top one): the same bits.
  PolicyWorkspace fresh, used;
  Eigen::MatrixXd u_all, u_one;
  policy.Act(x, &u_all, &used);
  PolicyScratch scratch;
  int clipped = 0;
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const Eigen::VectorXd state = x.row(r).transpose();
    Eigen::MatrixXd row = x.row(r);
    policy.Act(row, &u_one, r % 2 ? &used : &fresh);
    Eigen::Vector2d u;
    policy.ActInto(state.data(), u.data(), &scratch);
    const Eigen::VectorXd v = policy.Act(state);
    for (int j = 0; j < 2; ++j) {
      CAPTURE(r, j);
      REQUIRE(u(j) == u_one(0, j));
      REQUIRE(v(j) == u_one(0, j));
      clipped += u(j) == low(j) || u(j) == high(j);
    }
  }
  CHECK(clipped > 0);
  CHECK(clipped < 2 * x.rows());
  CHECK_THROWS_AS(policy.Act(Eigen::VectorXd::Zero(2)), Error);
}

TEST_CASE("policy: MeanBackward is the mean's exact gradient", "[policy]") {
  Rng rng(3);
  PolicyOptions options;
  options.hidden = {4, 3};
  options.output_scale = 1.0;
  Policy policy(2, Eigen::Vector2d(-2, -1), Eigen::Vector2d(2, 3), options, &rng);
  policy.SetObservationFilter(Eigen::RowVector2d(0.3, -0.2), Eigen::RowVector2d(1.5, 0.7));
  const Eigen::MatrixXd x = UniformStarts(5, 2, 1.0, 4);
  const Eigen::MatrixXd w = UniformStarts(5, 2, 1.0, 5);  // loss Σ w ⊙ μ
  PolicyWorkspace ws;
  policy.Mean(x, &ws);
  MlpParameters grads;
  Eigen::MatrixXd dx;
  policy.MeanBackward(w, &ws, &grads, &dx);
  const auto loss = [&](const Policy& p, const Eigen::MatrixXd& xs) {
    PolicyWorkspace pw;
    return (p.Mean(xs, &pw).array() * w.array()).sum();
  };
  const double h = 1e-6;
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    Eigen::MatrixXd xp = x, xm = x;
    xp.data()[k] += h;
    xm.data()[k] -= h;
    CHECK(dx.data()[k] == Approx((loss(policy, xp) - loss(policy, xm)) / (2 * h)).margin(1e-8));
  }
  for (Eigen::Index k = 0; k < grads[0].w.size(); ++k) {
    Policy plus = policy, minus = policy;
    (*plus.mutable_net()->mutable_layers())[0].w.data()[k] += h;
    (*minus.mutable_net()->mutable_layers())[0].w.data()[k] -= h;
    CHECK(grads[0].w.data()[k] == Approx((loss(plus, x) - loss(minus, x)) / (2 * h)).margin(1e-8));
  }
}

TEST_CASE("policy: StepBatch takes the planner's step", "[policy]") {
  const auto model = PendulumModel();
  ControlProblem problem = PendulumProblem();
  const Integrator integrator = GENERATE(Integrator::kEuler, Integrator::kRk4);
  const Eigen::MatrixXd x = PendulumStarts(4, 6);
  const Eigen::MatrixXd u = UniformStarts(4, 1, 2.0, 7);
  Eigen::MatrixXd next;
  StepScratch scratch;
  StepBatch(*model, problem, integrator, x, u, 0.0, &next, &scratch);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const Eigen::MatrixXd states =
        Rollout(*model, problem, x.row(r).transpose(), 0.0, u.row(r), integrator);
    CHECK((states.row(1) - next.row(r)).cwiseAbs().maxCoeff() < 1e-12);
  }
}

TEST_CASE("policy: the options explain what is wrong", "[policy]") {
  PolicyTrainerOptions o;
  CHECK_FALSE(o.Validate());
  o.policy.hidden = {64, 0};
  REQUIRE(o.Validate());
  CHECK(o.Validate()->field == "hidden[1]");
  o.policy.hidden = {64};
  o.ppo.minibatch = 5000;
  REQUIRE(o.Validate());
  CHECK(o.Validate()->field == "ppo.minibatch");
  o.kind = PolicyTrainerOptions::Kind::kGradient;  // the other trainer's block is checked too
  REQUIRE(o.Validate());
  CHECK(o.Validate()->field == "ppo.minibatch");
  o.ppo.minibatch = 128;
  CHECK_FALSE(o.Validate());
  o.gradient.horizon = 0;
  CHECK(o.Validate()->field == "gradient.horizon");
  CHECK(test::InvalidMessage([&] {
          MakePolicyTrainer(o, 2, Eigen::VectorXd::Ones(1) * -1, Eigen::VectorXd::Ones(1));
        }).find("gradient.horizon") == 0);
}

TEST_CASE("gradient: the gradient is the discounted return's, through model and clip", "[policy]") {
  const auto model = PendulumModel();
  const ControlProblem problem = PendulumProblem();
  const Integrator integrator = GENERATE(Integrator::kEuler, Integrator::kRk4);
  PolicyTrainerOptions o;
  o.kind = PolicyTrainerOptions::Kind::kGradient;
  o.integrator = integrator;
  o.policy.hidden = {6};
  o.policy.output_scale = 1.0;  // some actions clipped, some not
  o.gradient.horizon = 15;
  GradientTrainer trainer(o, 3, problem.u_low, problem.u_high);
  const Eigen::MatrixXd x0 = PendulumStarts(5, 13);
  MlpParameters grads, unused;
  int64_t diverged = 0;
  const double ret = trainer.Gradient(*model, problem, x0, &grads, &diverged);
  REQUIRE(std::isfinite(ret));
  const double h = 1e-6;
  double largest = 0.0;
  for (int l = 0; l < 2; ++l) {
    for (Eigen::Index k = 0; k < grads[l].w.size(); ++k) {
      double& w = (*trainer.mutable_policy()->mutable_net()->mutable_layers())[l].w.data()[k];
      const double saved = w;
      w = saved + h;
      const double plus = trainer.Gradient(*model, problem, x0, &unused, &diverged);
      w = saved - h;
      const double minus = trainer.Gradient(*model, problem, x0, &unused, &diverged);
      w = saved;
      const double fd = -(plus - minus) / (2 * h);  // the gradient of the cost
      CAPTURE(l, k, fd, grads[l].w.data()[k]);
      CHECK(grads[l].w.data()[k] == Approx(fd).margin(1e-5 * (1 + std::abs(fd))));
      largest = std::max(largest, std::abs(fd));
    }
  }
  CHECK(largest > 1e-2);
  CHECK(diverged == 0);
}

TEST_CASE("gradient: a linear policy's gain approaches the discounted LQR gain", "[policy]") {
  const auto model = LinearModel();
  const ControlProblem problem = LinearProblem(20.0);
  PolicyTrainerOptions o;
  o.kind = PolicyTrainerOptions::Kind::kGradient;
  o.policy.hidden = {};  // u = c + h·(W·x + b): a linear policy
  o.gradient.horizon = 60;
  o.gradient.learning_rate = 2e-3;
  // Adam's second moment remembers the unstable start's huge gradients for thousands of steps
  // and then barely moves; a capped norm keeps its steps at the learning rate.
  o.gradient.grad_clip = 1.0;
  o.seed = 1;
  auto trainer = MakePolicyTrainer(o, 2, problem.u_low, problem.u_high);
  REQUIRE(std::string(trainer->kind()) == "gradient");

  const double gamma = o.gradient.gamma, dt = problem.dt;
  Eigen::Matrix2d a;
  a << 1.0, dt, 0.3 * dt, 1.0;
  const Eigen::Vector2d b(0.0, dt);
  const LqrResult lqr = SolveDiscreteLqr(std::sqrt(gamma) * a, std::sqrt(gamma) * b,
                                         Eigen::Vector2d(1.0, 0.1).asDiagonal().toDenseMatrix(),
                                         Eigen::MatrixXd::Constant(1, 1, 0.1));
  const auto gain = [&] {
    const Policy& p = trainer->policy();
    return Eigen::RowVectorXd(-p.half_range()(0) * p.net().layers()[0].w.col(0).transpose());
  };
  const Eigen::MatrixXd starts = UniformStarts(256, 2, 1.0, 9);
  Rng rng(2);
  const auto start = std::chrono::steady_clock::now();
  const TrainResult r = trainer->Train(*model, problem, starts, 500LL * 64 * 60, &rng);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double error = (gain() - lqr.k).norm() / lqr.k.norm();
  INFO("LQ: K = " << gain() << ", LQR K = " << lqr.k << ", relative error " << error << ", "
                  << r.iterations << " iterations, " << r.surrogate_steps << " steps, " << seconds
                  << " s, bias " << trainer->policy().net().layers()[0].b(0));
  CHECK(r.iterations == 500);
  CHECK(r.diverged == 0);
  CHECK(error < 0.01);
  CHECK(std::abs(trainer->policy().net().layers()[0].b(0)) * 20.0 < 0.05);
}

TEST_CASE("gradient: the pendulum's surrogate return rises from the random policy", "[policy]") {
  const auto model = PendulumModel();
  const ControlProblem problem = PendulumProblem();
  PolicyTrainerOptions o;
  o.kind = PolicyTrainerOptions::Kind::kGradient;
  o.seed = 3;
  auto trainer = MakePolicyTrainer(o, 3, problem.u_low, problem.u_high);
  const Eigen::MatrixXd starts = PendulumStarts(256, 10), eval = PendulumStarts(20, 11);
  const auto evaluate = [&] {
    return EvaluatePolicy(trainer->policy(), *model, problem, Integrator::kEuler, eval, 200);
  };
  std::vector<double> returns{evaluate()};
  Rng rng(4);
  double seconds = 0.0;
  int64_t steps = 0;
  for (int round = 0; round < 4; ++round) {
    const TrainResult r = trainer->Train(*model, problem, starts, 60LL * 64 * 50, &rng);
    seconds += r.seconds;
    steps += r.surrogate_steps;
    returns.push_back(evaluate());
  }
  std::ostringstream os;
  for (double v : returns) os << v << " ";
  INFO("pendulum: returns " << os.str() << "after " << steps << " steps, " << seconds << " s");
  for (size_t i = 1; i < returns.size(); ++i) CHECK(returns[i] > returns[i - 1] - 20.0);
  CHECK(returns.back() > returns.front() + 200.0);
}

TEST_CASE("gradient: the same seeds give the same bits", "[policy]") {
  const auto model = PendulumModel();
  const ControlProblem problem = PendulumProblem();
  PolicyTrainerOptions o;
  o.kind = PolicyTrainerOptions::Kind::kGradient;
  o.gradient.horizon = 10;
  o.gradient.batch = 8;
  const Eigen::MatrixXd starts = PendulumStarts(32, 12);
  const auto train = [&] {
    auto trainer = MakePolicyTrainer(o, 3, problem.u_low, problem.u_high);
    Rng rng(5);
    trainer->Train(*model, problem, starts, 5 * 8 * 10, &rng);
    return trainer->policy().net().layers();
  };
  const MlpParameters a = train(), b = train();
  for (size_t l = 0; l < a.size(); ++l) {
    CHECK(a[l].w == b[l].w);
    CHECK(a[l].b == b[l].b);
  }
}

TEST_CASE("gradient: a rollout that diverges contributes nothing", "[policy]") {
  // ẋ = x²: from x = 30 the Euler steps overflow within the horizon, from 0.1 they do not.
  const auto model = MakeModel(2, {"x"}, {"u"}, {{0, "x^2"}}, {1.0});
  ControlProblem problem;
  problem.dt = 0.1;
  problem.u_low = Eigen::VectorXd::Constant(1, -1.0);
  problem.u_high = Eigen::VectorXd::Constant(1, 1.0);
  problem.cost = Cost({MakeTerm(CostTerm::Kind::kState, 0, 1.0)});
  PolicyTrainerOptions o;
  o.kind = PolicyTrainerOptions::Kind::kGradient;
  o.gradient.horizon = 40;
  o.gradient.batch = 2;
  GradientTrainer trainer(o, 1, problem.u_low, problem.u_high);
  Eigen::MatrixXd x0(2, 1);
  x0 << 0.1, 30.0;
  int64_t diverged = 0;
  const double ret = trainer.Update(*model, problem, x0, &diverged);
  CHECK(diverged == 1);
  CHECK(std::isfinite(ret));
  for (const DenseLayer& layer : trainer.policy().net().layers()) {
    CHECK(layer.w.allFinite());
    CHECK(layer.b.allFinite());
  }
}

// ---- ppo -------------------------------------------------------------------------------------

TEST_CASE("ppo: GAE matches a hand-computed trajectory", "[policy]") {
  // γ = 0.9, λ = 0.5. δ_k = r_k + γ·V_{k+1}·(not terminal) − V_k, A_k = δ_k + γλ·A_{k+1}.
  const Eigen::VectorXd r = (Eigen::VectorXd(3) << 1.0, -2.0, 0.5).finished();
  const Eigen::VectorXd v = (Eigen::VectorXd(3) << 0.5, 1.0, -1.0).finished();
  // Bootstrapped from V(x_3) = 2: δ = (1 + 0.9 − 0.5, −2 − 0.9 − 1, 0.5 + 1.8 + 1)
  //   = (1.4, −3.9, 3.3); A_2 = 3.3, A_1 = −3.9 + 0.45·3.3 = −2.415, A_0 = 1.4 − 1.08675.
  const Eigen::VectorXd a = Gae(r, v, {0, 0, 0}, 2.0, 0.9, 0.5);
  CHECK(a(2) == Approx(3.3).margin(1e-12));
  CHECK(a(1) == Approx(-2.415).margin(1e-12));
  CHECK(a(0) == Approx(0.31325).margin(1e-12));
  // Terminal after step 1: δ_1 = −2 − 1 = −3, and A_1 does not see step 2; the bootstrap is
  // ignored when the last step is terminal: δ_2 = 0.5 + 1 = 1.5.
  const Eigen::VectorXd b = Gae(r, v, {0, 1, 1}, 2.0, 0.9, 0.5);
  CHECK(b(2) == Approx(1.5).margin(1e-12));
  CHECK(b(1) == Approx(-3.0).margin(1e-12));
  CHECK(b(0) == Approx(1.4 - 0.45 * 3.0).margin(1e-12));
  // λ = 1 is the discounted return minus the value.
  const Eigen::VectorXd c = Gae(r, v, {0, 0, 0}, 2.0, 0.9, 1.0);
  CHECK(c(0) == Approx(1.0 - 0.9 * 2.0 + 0.81 * 0.5 + 0.729 * 2.0 - 0.5).margin(1e-12));
}

TEST_CASE("ppo: the loss's gradient matches central differences", "[policy]") {
  Rng rng(21);
  PolicyOptions po;
  po.hidden = {5};
  po.output_scale = 1.0;
  Eigen::VectorXd low(2), high(2);
  low << -1.0, -3.0;
  high << 1.0, 1.0;
  Policy policy(3, low, high, po, &rng);
  *policy.mutable_log_std() << -0.3, 0.2;
  policy.SetObservationFilter((Eigen::RowVectorXd(3) << 0.1, -0.2, 0.3).finished(),
                              (Eigen::RowVectorXd(3) << 1.5, 0.7, 2.0).finished());
  Mlp value({3, 4, 1}, WeightInit::kXavierUniform, &rng, Activation::kTanh);
  PpoOptions o;
  o.entropy_coef = 0.05;
  const int m = 12;
  PpoSamples s;
  s.x = Eigen::MatrixXd::Random(m, 3);
  s.a = Eigen::MatrixXd::Random(m, 2) * 2.0;
  PolicyWorkspace pws;
  // Old log-probs near the current ones so that some ratios are clipped and some are not.
  s.logp_old = GaussianLogProb(policy, s.x, s.a, &pws) + Eigen::VectorXd::Random(m) * 0.4;
  s.advantage = Eigen::VectorXd::Random(m);
  s.value_old = Eigen::VectorXd::Random(m);
  s.value_target = Eigen::VectorXd::Random(m) * 2.0;
  PpoWorkspace ws;
  PpoGradients g;
  const double loss = PpoLoss(policy, value, o, s, &g, &ws);
  CHECK(std::isfinite(loss));
  PpoGradients scratch;
  const auto at = [&](double* p, double h) {
    const double keep = *p;
    *p = keep + h;
    const double up = PpoLoss(policy, value, o, s, &scratch, &ws);
    *p = keep - h;
    const double down = PpoLoss(policy, value, o, s, &scratch, &ws);
    *p = keep;
    return (up - down) / (2 * h);
  };
  const double h = 1e-6;
  MlpParameters& pl = *policy.mutable_net()->mutable_layers();
  for (size_t l = 0; l < pl.size(); ++l) {
    for (Eigen::Index i = 0; i < pl[l].w.size(); ++i) {
      CAPTURE(l, i);
      CHECK(g.policy[l].w.data()[i] == Approx(at(pl[l].w.data() + i, h)).margin(1e-7));
    }
    CHECK(g.policy[l].b(0) == Approx(at(pl[l].b.data(), h)).margin(1e-7));
  }
  for (Eigen::Index j = 0; j < 2; ++j) {
    CHECK(g.log_std(j) == Approx(at(policy.mutable_log_std()->data() + j, h)).margin(1e-7));
  }
  MlpParameters& vl = *value.mutable_layers();
  for (size_t l = 0; l < vl.size(); ++l) {
    for (Eigen::Index i = 0; i < vl[l].w.size(); ++i) {
      CAPTURE(l, i);
      CHECK(g.value[l].w.data()[i] == Approx(at(vl[l].w.data() + i, h)).margin(1e-7));
    }
  }
}

namespace {

// ẋ = u (x' = x + u·dt with Euler, dt 0.1), cost x², u in [−1, 1]: the best policy drives x
// to 0 at full speed.
struct Integrator1d {
  std::shared_ptr<const SparseModel> model = MakeModel(1, {"x"}, {"u"}, {{0, "u"}}, {1.0});
  ControlProblem problem;
  Integrator1d() {
    problem.dt = 0.1;
    problem.u_low = Eigen::VectorXd::Constant(1, -1.0);
    problem.u_high = Eigen::VectorXd::Constant(1, 1.0);
    problem.cost = Cost({MakeTerm(CostTerm::Kind::kState, 0, 1.0)});
  }
};

PolicyTrainerOptions SmallPpo() {
  PolicyTrainerOptions o;
  o.kind = PolicyTrainerOptions::Kind::kPpo;
  o.policy.hidden = {32, 32};
  o.ppo.value_hidden = {32, 32};
  o.rollout_length = 50;
  o.ppo.batch = 2000;
  o.ppo.epochs = 10;
  return o;
}

}  // namespace

TEST_CASE("ppo: the mean action's return rises on a 1-D integrator", "[policy]") {
  const Integrator1d sys;
  PolicyTrainerOptions o = SmallPpo();
  o.seed = 7;
  auto trainer = MakePolicyTrainer(o, 1, sys.problem.u_low, sys.problem.u_high);
  REQUIRE(std::string(trainer->kind()) == "ppo");
  const Eigen::MatrixXd starts = UniformStarts(256, 1, 2.0, 30),
                        eval = UniformStarts(50, 1, 2.0, 31);
  const auto evaluate = [&] {
    return EvaluatePolicy(trainer->policy(), *sys.model, sys.problem, Integrator::kEuler, eval, 50);
  };
  const double before = evaluate();
  Rng rng(8);
  const TrainResult r = trainer->Train(*sys.model, sys.problem, starts, 20 * 2000, &rng);
  const double after = evaluate();
  std::ostringstream os;
  for (double v : r.history) os << v << " ";
  INFO("1-D: return " << before << " -> " << after << " in " << r.surrogate_steps << " steps, "
                      << r.seconds << " s; batch returns " << os.str() << "; std "
                      << trainer->policy().ActionStd());
  // The optimum: full speed towards 0, u = −clamp(x/dt, ±1) (the cost is x² alone).
  double optimum = 0.0;
  for (Eigen::Index i = 0; i < eval.rows(); ++i) {
    double x = eval(i, 0);
    for (int k = 0; k < 50; ++k) {
      optimum -= x * x / static_cast<double>(eval.rows());
      x += 0.1 * std::clamp(-x / 0.1, -1.0, 1.0);
    }
  }
  INFO("optimum " << optimum);
  CHECK(r.iterations == 20);
  CHECK(r.diverged == 0);
  // The returns are negative: from ~9x the optimum's cost to within 25 % of it.
  CHECK(before < 5.0 * optimum);
  CHECK(after > 1.25 * optimum);
}

TEST_CASE("ppo: the same seeds give the same bits", "[policy]") {
  const Integrator1d sys;
  PolicyTrainerOptions o = SmallPpo();
  o.ppo.batch = 200;
  o.ppo.minibatch = 64;
  o.ppo.epochs = 3;
  const Eigen::MatrixXd starts = UniformStarts(32, 1, 2.0, 32);
  const auto train = [&] {
    PpoTrainer trainer(o, 1, sys.problem.u_low, sys.problem.u_high);
    Rng rng(9);
    trainer.Train(*sys.model, sys.problem, starts, 3 * 200, &rng);
    return std::make_tuple(trainer.policy().net().layers(), trainer.value_net().layers(),
                           trainer.policy().log_std(), trainer.policy().obs_mean());
  };
  const auto a = train(), b = train();
  const auto same = [](const MlpParameters& p, const MlpParameters& q) {
    for (size_t l = 0; l < p.size(); ++l) {
      if (p[l].w != q[l].w || p[l].b != q[l].b) return false;
    }
    return true;
  };
  CHECK(same(std::get<0>(a), std::get<0>(b)));
  CHECK(same(std::get<1>(a), std::get<1>(b)));
  CHECK(std::get<2>(a) == std::get<2>(b));
  CHECK(std::get<3>(a) == std::get<3>(b));
}

TEST_CASE("ppo: an episode that diverges ends there and leaves the weights finite", "[policy]") {
  // ẋ = x²: from x = 30 the Euler steps overflow within the rollout, from 0.1 they do not.
  const auto model = MakeModel(2, {"x"}, {"u"}, {{0, "x^2"}}, {1.0});
  ControlProblem problem;
  problem.dt = 0.1;
  problem.u_low = Eigen::VectorXd::Constant(1, -1.0);
  problem.u_high = Eigen::VectorXd::Constant(1, 1.0);
  problem.cost = Cost({MakeTerm(CostTerm::Kind::kState, 0, 1.0)});
  PolicyTrainerOptions o = SmallPpo();
  o.rollout_length = 40;
  o.ppo.batch = 160;
  o.ppo.minibatch = 32;
  o.ppo.epochs = 2;
  PpoTrainer trainer(o, 1, problem.u_low, problem.u_high);
  Eigen::MatrixXd starts(2, 1);
  starts << 0.1, 30.0;
  Rng rng(10);
  const TrainResult r = trainer.Train(*model, problem, starts, 2 * 160, &rng);
  CHECK(r.diverged > 0);
  CHECK(std::isfinite(r.surrogate_return));
  for (const MlpParameters* net :
       {&trainer.policy().net().layers(), &trainer.value_net().layers()}) {
    for (const DenseLayer& layer : *net) {
      CHECK(layer.w.allFinite());
      CHECK(layer.b.allFinite());
    }
  }
  CHECK(trainer.policy().log_std().allFinite());
  // The filter is the bounded row's, not the blow-up's (x² overflows beyond 1e154).
  CHECK(trainer.policy().obs_std()(0) < 1.0);
}

}  // namespace sindyrl
