// The fused rollout kernel: against the generic Θ·Ξᵀ path, every instruction-set path against
// the portable one, the same bits on one thread or two, the vector math on the ranges the kernel
// feeds it, RK4 and discrete models, and ensembles.
//
// The tolerance (docs/design.md, "Planning"): per-row costs within 1e-9·max(1, |cost|) of the
// portable path, and of the generic path, on horizons up to 30 of these models; a row is finite
// on one path exactly when it is on the other.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>

#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "mechanics/mass_matrix_model.hpp"
#include "model/sparse_model.hpp"
#include "nn/kernel_isa.hpp"
#include "planner/planner.hpp"
#include "planner/planner_kinds.hpp"
#include "planner/rollout_internal.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;
using nn::KernelIsa;
constexpr KernelIsa kAllIsas[] = {KernelIsa::kBaseline, KernelIsa::kAvx2, KernelIsa::kAvx512};
constexpr double kTolerance = 1e-9;
constexpr double kInf = std::numeric_limits<double>::infinity();

bool SameBits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
}

// Largest scaled difference where both are finite; +inf if finiteness differs anywhere.
double CostDiff(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  REQUIRE(a.rows() == b.rows());
  REQUIRE(a.cols() == b.cols());
  double worst = 0.0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    const double x = a(i), y = b(i);
    if (std::isfinite(x) != std::isfinite(y)) return kInf;
    if (!std::isfinite(x)) continue;
    worst = std::max(worst, std::abs(x - y) / std::max(1.0, std::abs(y)));
  }
  return worst;
}

std::shared_ptr<const SparseModel> MakeSparse(const LibraryOptions& lib, const Names& vars, int nx,
                                              const Eigen::MatrixXd& coef,
                                              ModelTime time = ModelTime::kContinuous,
                                              std::vector<Eigen::MatrixXd> members = {}) {
  FeatureLibrary library(lib, vars);
  REQUIRE(coef.cols() == library.size());
  FitResult fit;
  fit.coefficients = coef;
  fit.support = (coef.array() != 0.0).matrix();
  fit.nonzero = static_cast<int>(fit.support.count());
  fit.rmse = Eigen::VectorXd::Zero(nx);
  return std::make_shared<const SparseModel>(ModelKind::kSindy, std::move(library), nx,
                                             static_cast<int>(vars.size()) - nx, std::move(fit),
                                             std::vector<std::string>{}, time, std::move(members));
}

LibraryOptions Degree(int d) {
  LibraryOptions lib;
  lib.polynomial_degree = d;
  return lib;
}

int Column(const FeatureLibrary& lib, const std::string& name) {
  const Names n = lib.names();
  const auto it = std::find(n.begin(), n.end(), name);
  REQUIRE(it != n.end());
  return static_cast<int>(it - n.begin());
}

const Names kPendulumVars = {"cos_th", "sin_th", "thdot", "u"};

// The pendulum in the degree-2 library, as a noisy fit gives it: the true terms and, with
// `noise`, small spurious ones everywhere else (seeded).
Eigen::MatrixXd PendulumCoefficients(double noise, uint64_t seed) {
  const FeatureLibrary lib(Degree(2), kPendulumVars);
  Rng rng(seed);
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(3, lib.size());
  for (Eigen::Index i = 0; i < c.size(); ++i) {
    if (rng.Uniform() < 0.5) c(i) = rng.Normal(0.0, noise);
  }
  c(0, Column(lib, "sin_th thdot")) = -1.0;
  c(1, Column(lib, "cos_th thdot")) = 1.0;
  c(2, Column(lib, "sin_th")) = -9.81 + rng.Normal(0.0, 10 * noise);
  c(2, Column(lib, "thdot")) = -0.1;
  c(2, Column(lib, "u")) = 1.0;
  return c;
}

std::shared_ptr<const SparseModel> Pendulum(double noise = 0.02, uint64_t seed = 1) {
  return MakeSparse(Degree(2), kPendulumVars, 3, PendulumCoefficients(noise, seed));
}

// Trigonometric factors of every kind: sin and cos of one variable (one sincos), a cosine alone,
// a sine alone, products with powers, the constant.
std::shared_ptr<const SparseModel> Trig() {
  LibraryOptions lib;
  lib.polynomial_degree = 1;
  lib.terms = {"sin(thdot)", "cos(thdot) * u",          "sin_th * thdot^2",
               "cos(u)",     "sin(thdot) * cos(thdot)", "cos_th * sin(cos_th)"};
  const FeatureLibrary library(lib, kPendulumVars);
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(3, library.size());
  c(0, Column(library, "sin_th")) = -0.5;
  c(0, Column(library, "sin(thdot)")) = -0.4;
  c(0, Column(library, "cos_th sin(cos_th)")) = 0.05;
  c(1, Column(library, "cos_th")) = 0.5;
  c(1, Column(library, "cos(thdot) u")) = 0.1;
  c(1, Column(library, "1")) = 0.02;
  c(2, Column(library, "sin_th")) = -9.0;
  c(2, Column(library, "sin_th thdot^2")) = -0.01;
  c(2, Column(library, "cos(u)")) = 0.3;
  c(2, Column(library, "sin(thdot) cos(thdot)")) = 0.2;
  c(2, Column(library, "u")) = 1.0;
  return MakeSparse(lib, kPendulumVars, 3, c);
}

// ṗ = v, v̇ = −2p − 0.3v + u + 0.1 + small cubic terms.
Eigen::MatrixXd OscillatorCoefficients(int degree, uint64_t seed) {
  const FeatureLibrary lib(Degree(degree), {"p", "v", "u"});
  Rng rng(seed);
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(2, lib.size());
  if (degree >= 3) {
    for (Eigen::Index i = 0; i < c.size(); ++i) {
      if (rng.Uniform() < 0.3) c(i) = rng.Normal(0.0, 0.01);
    }
  }
  c(0, Column(lib, "v")) = 1.0;
  c(1, Column(lib, "p")) = -2.0;
  c(1, Column(lib, "v")) = -0.3;
  c(1, Column(lib, "u")) = 1.0;
  c(1, Column(lib, "1")) = 0.1;
  return c;
}

std::shared_ptr<const SparseModel> Oscillator(int degree = 2, uint64_t seed = 3) {
  return MakeSparse(Degree(degree), {"p", "v", "u"}, 2, OscillatorCoefficients(degree, seed));
}

// The oscillator as a map: x_{k+1} = x_k + dt·f(x_k, u_k), in the same library.
std::shared_ptr<const SparseModel> DiscreteOscillator() {
  const FeatureLibrary lib(Degree(2), {"p", "v", "u"});
  Eigen::MatrixXd c = 0.05 * OscillatorCoefficients(2, 3);
  c(0, Column(lib, "p")) += 1.0;
  c(1, Column(lib, "v")) += 1.0;
  return MakeSparse(Degree(2), {"p", "v", "u"}, 2, c, ModelTime::kDiscrete);
}

CostTerm Term(CostTerm::Kind kind, int index, double target, double weight) {
  CostTerm t;
  t.kind = kind;
  t.index = index;
  t.target = target;
  t.weight = weight;
  return t;
}

ControlProblem AngleProblem() {
  ControlProblem p;
  p.dt = 0.05;
  p.u_low = Eigen::VectorXd::Constant(1, -4.0);
  p.u_high = Eigen::VectorXd::Constant(1, 4.0);
  p.angles = {AnglePair{0, 1}};
  CostTerm angle = Term(CostTerm::Kind::kAngle, 0, M_PI, 1.0);
  angle.sin_index = 1;
  CostTerm rate = Term(CostTerm::Kind::kStateReference, 2, 0.0, 0.1);
  rate.reference = SineReference{0.5, 3.0, 0.2, 0.1};
  p.cost = Cost({angle, rate, Term(CostTerm::Kind::kAction, 0, 0.0, 0.001)});
  return p;
}

ControlProblem TrackingProblem() {
  ControlProblem p;
  p.dt = 0.05;
  p.u_low = Eigen::VectorXd::Constant(1, -4.0);
  p.u_high = Eigen::VectorXd::Constant(1, 4.0);
  CostTerm track = Term(CostTerm::Kind::kStateReference, 0, 0.0, 1.0);
  track.reference.period = 10.0;
  p.cost = Cost({track, Term(CostTerm::Kind::kState, 1, 0.2, 0.05),
                 Term(CostTerm::Kind::kAction, 0, 0.0, 0.01)});
  return p;
}

// ---- mass-matrix models: the kernel solves M(q)·ẇ = r per lane (Cramer) -------------------

std::shared_ptr<const MassMatrixModel> MakeMassMatrix(
    const MassMatrixBasisPtr& basis, const Eigen::MatrixXd& mass, const Eigen::MatrixXd& force,
    std::vector<std::shared_ptr<const MassMatrixModel>> members = {}) {
  FitResult fit;
  fit.coefficients = force;
  fit.support = (force.array() != 0.0).matrix();
  fit.nonzero = static_cast<int>(fit.support.count());
  fit.rmse = Eigen::VectorXd::Zero(force.rows());
  return std::make_shared<const MassMatrixModel>(ModelKind::kSindy, basis, mass, std::move(fit),
                                                 std::move(members));
}

// The exact kinematic rows, as the fit writes them into r's library.
void Kinematics(const MassMatrixBasis& b, Eigen::MatrixXd* force) {
  for (int i = 0; i < b.nv(); ++i) {
    const Coordinate& c = b.mechanics().coordinates[static_cast<size_t>(i)];
    if (!c.angle) {
      (*force)(c.index, b.force_index_velocity(0, i)) = 1.0;
      continue;
    }
    (*force)(c.angle->cos_index, b.force_index_velocity(b.trig_sin(i), i)) = -1.0;
    (*force)(c.angle->sin_index, b.force_index_velocity(b.trig_cos(i), i)) = 1.0;
  }
}

// The cart-pole: x, x_dot, cos_th, sin_th, thdot; ẍ + 0.125 c·θ̈ = u − 0.1 ẋ + 0.125 s·θ̇²,
// θ̈ + 3 c·ẍ = −29.46 s (scale perturbs the constants, for an ensemble's members).
std::shared_ptr<const MassMatrixModel> MassCartpole(
    double scale = 1.0, std::vector<std::shared_ptr<const MassMatrixModel>> members = {}) {
  Mechanics m;
  m.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{2, 3}}};
  m.velocities = {1, 4};
  const auto b = std::make_shared<const MassMatrixBasis>(
      m, Names{"x", "x_dot", "cos_th", "sin_th", "thdot"}, Names{"u"});
  const int k = b->trig_size();
  Eigen::MatrixXd mass = Eigen::MatrixXd::Zero(2, 2 * k);
  mass(0, k + Column(b->trig(), "cos_th")) = 0.125 * scale;
  mass(1, Column(b->trig(), "cos_th")) = 3.0;
  Eigen::MatrixXd force = Eigen::MatrixXd::Zero(5, b->force_size());
  Kinematics(*b, &force);
  force(1, Column(b->force(), "u")) = 1.0;
  force(1, Column(b->force(), "x_dot")) = -0.1 * scale;
  force(1, Column(b->force(), "sin_th thdot^2")) = 0.125 * scale;
  force(4, Column(b->force(), "sin_th")) = -29.46 / scale;
  return MakeMassMatrix(b, mass, force, std::move(members));
}

std::shared_ptr<const MassMatrixModel> MassCartpoleEnsemble() {
  std::vector<std::shared_ptr<const MassMatrixModel>> members;
  for (double s : {0.9, 1.0, 1.15}) members.push_back(MassCartpole(s));
  return MassCartpole(1.0, members);
}

// A cart with two poles: x, c1, s1, c2, s2, v, w1, w2; a full 3 × 3 M(q) with the coupling
// through cos(θ₁ − θ₂) = c1 c2 + s1 s2.
std::shared_ptr<const MassMatrixModel> MassDoublePendulum() {
  Mechanics m;
  m.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{1, 2}},
                   Coordinate{-1, AnglePair{3, 4}}};
  m.velocities = {5, 6, 7};
  const auto b = std::make_shared<const MassMatrixBasis>(
      m, Names{"x", "c1", "s1", "c2", "s2", "v", "w1", "w2"}, Names{"u"});
  const int k = b->trig_size();
  auto trig = [&](const std::string& t) { return Column(b->trig(), t); };
  Eigen::MatrixXd mass = Eigen::MatrixXd::Zero(3, 3 * k);
  mass(0, k + trig("c1")) = 0.2;
  mass(0, 2 * k + trig("c2")) = 0.05;
  mass(1, trig("c1")) = 1.5;
  mass(1, 2 * k + trig("c1 c2")) = 0.4;
  mass(1, 2 * k + trig("s1 s2")) = 0.4;
  mass(2, trig("c2")) = 1.2;
  mass(2, k + trig("c1 c2")) = 0.8;
  mass(2, k + trig("s1 s2")) = 0.8;
  Eigen::MatrixXd force = Eigen::MatrixXd::Zero(8, b->force_size());
  Kinematics(*b, &force);
  auto psi = [&](const std::string& t) { return Column(b->force(), t); };
  force(5, psi("u")) = 1.0;
  force(5, psi("v")) = -0.1;
  force(5, psi("s1 w1^2")) = 0.2;
  force(6, psi("s1")) = -22.0;
  force(6, psi("c1 s2 w2^2")) = 0.4;
  force(6, psi("s1 c2 w2^2")) = -0.4;
  force(7, psi("s2")) = -18.0;
  force(7, psi("w2")) = -0.05;
  return MakeMassMatrix(b, mass, force);
}

// bound: |u| ≤ bound (a tame one keeps the double pendulum out of its chaotic motion, where
// any two paths' rounding would grow beyond the tolerance within the horizon).
ControlProblem CartProblem(int nx, const std::vector<AnglePair>& angles, double bound = 10.0) {
  ControlProblem p;
  p.dt = 0.05;
  p.u_low = Eigen::VectorXd::Constant(1, -bound);
  p.u_high = Eigen::VectorXd::Constant(1, bound);
  p.angles = angles;
  std::vector<CostTerm> terms{Term(CostTerm::Kind::kState, 0, 0.0, 1.0)};
  for (const AnglePair& a : angles) {
    CostTerm t = Term(CostTerm::Kind::kAngle, a.cos_index, 0.0, 1.0);
    t.sin_index = a.sin_index;
    terms.push_back(t);
  }
  terms.push_back(Term(CostTerm::Kind::kState, nx - 1, 0.0, 0.01));
  terms.push_back(Term(CostTerm::Kind::kAction, 0, 0.0, 0.001));
  p.cost = Cost(terms);
  return p;
}

struct Case {
  std::string name;
  std::shared_ptr<const DynamicsModel> model;
  ControlProblem problem;
  Eigen::VectorXd x0;
};

std::vector<Case> Cases() {
  const Eigen::Vector3d hanging(std::cos(0.3), std::sin(0.3), 0.2);
  return {
      {"pendulum", Pendulum(), AngleProblem(), hanging},
      {"pendulum, no noise", Pendulum(0.0), AngleProblem(), hanging},
      {"trig", Trig(), AngleProblem(), hanging},
      {"oscillator", Oscillator(), TrackingProblem(), Eigen::Vector2d(0.05, 0.0)},
      {"oscillator, cubic", Oscillator(3), TrackingProblem(), Eigen::Vector2d(0.3, -0.2)},
      {"oscillator, discrete", DiscreteOscillator(), TrackingProblem(), Eigen::Vector2d(0.05, 0.0)},
      {"mass-matrix cart-pole", MassCartpole(), CartProblem(5, {AnglePair{2, 3}}),
       (Eigen::VectorXd(5) << 0.1, 0.0, std::cos(2.8), std::sin(2.8), 0.3).finished()},
      {"mass-matrix cart-double-pendulum", MassDoublePendulum(),
       CartProblem(8, {AnglePair{1, 2}, AnglePair{3, 4}}, 2.0),
       (Eigen::VectorXd(8) << 0.0, std::cos(0.3), std::sin(0.3), std::cos(-0.2), std::sin(-0.2),
        0.0, 0.2, -0.1)
           .finished()}};
}

ActionTape Draws(int rows, int horizon, const ControlProblem& p, uint64_t seed) {
  ActionTape tape;
  tape.Resize(rows, horizon, static_cast<int>(p.u_low.size()));
  DrawUniform({seed, 0, 0, DrawPurpose::kUniformAction}, p, &tape, KernelIsa::kBaseline, 1);
  return tape;
}

RolloutBatch Single() {
  RolloutBatch b;
  b.members = {kAggregateMember};
  return b;
}

Eigen::MatrixXd Costs(const DynamicsModel& model, const ControlProblem& p,
                      const Eigen::VectorXd& x0, const ActionTape& tape, RolloutOptions o,
                      const RolloutBatch& batch = Single(), double t0 = 0.35) {
  Eigen::MatrixXd costs;
  RolloutWorkspace ws;
  EvaluateBatch(model, p, x0, t0, ViewOf(tape), batch, o, &costs, &ws);
  return costs;
}

RolloutOptions On(RolloutPath path, std::optional<KernelIsa> isa = std::nullopt, int threads = 1,
                  Integrator integrator = Integrator::kEuler) {
  RolloutOptions o;
  o.path = path;
  o.isa = isa;
  o.threads = threads;
  o.integrator = integrator;
  return o;
}

const int kRowCounts[] = {1, 7, 63, 64, 65, 130, 1001};

TEST_CASE("kernel: every path agrees with the generic Θ·Ξᵀ path and with the portable one",
          "[rollout][kernel]") {
  for (const Case& c : Cases()) {
    for (Integrator integrator : {Integrator::kEuler, Integrator::kRk4}) {
      for (int n : kRowCounts) {
        const ActionTape tape = Draws(n, 30, c.problem, static_cast<uint64_t>(n));
        const Eigen::MatrixXd generic =
            Costs(*c.model, c.problem, c.x0, tape, On(RolloutPath::kGeneric, {}, 1, integrator));
        const Eigen::MatrixXd portable =
            Costs(*c.model, c.problem, c.x0, tape,
                  On(RolloutPath::kKernel, KernelIsa::kBaseline, 1, integrator));
        CAPTURE(c.name, IntegratorName(integrator), n);
        CHECK(generic.allFinite());
        CHECK(CostDiff(portable, generic) < kTolerance);
        for (KernelIsa isa : kAllIsas) {
          if (!nn::KernelIsaAvailable(isa)) continue;
          CAPTURE(nn::KernelIsaName(isa));
          const Eigen::MatrixXd k =
              Costs(*c.model, c.problem, c.x0, tape, On(RolloutPath::kKernel, isa, 1, integrator));
          CHECK(CostDiff(k, portable) < kTolerance);
          CHECK(CostDiff(k, generic) < kTolerance);
        }
      }
    }
  }
}

TEST_CASE("kernel: RK4 is fourth order, Euler first (against a fine reference)",
          "[rollout][kernel]") {
  // A row's rollout with a constant action: halving dt shrinks RK4's error 16-fold.
  const auto model = Oscillator();
  ControlProblem p = TrackingProblem();
  const Eigen::VectorXd x0 = Eigen::Vector2d(0.5, 0.0);
  const auto final_state = [&](double dt, Integrator integrator) -> Eigen::MatrixXd {
    p.dt = dt;
    const int steps = static_cast<int>(std::lround(1.0 / dt));
    return Rollout(*model, p, x0, 0.0, Eigen::MatrixXd::Constant(steps, 1, 0.7), integrator)
        .bottomRows(1);
  };
  const Eigen::MatrixXd truth = final_state(1e-4, Integrator::kRk4);
  const double rk4_coarse = (final_state(0.1, Integrator::kRk4) - truth).norm();
  const double rk4_fine = (final_state(0.05, Integrator::kRk4) - truth).norm();
  const double euler_coarse = (final_state(0.1, Integrator::kEuler) - truth).norm();
  const double euler_fine = (final_state(0.05, Integrator::kEuler) - truth).norm();
  CAPTURE(rk4_coarse, rk4_fine, euler_coarse, euler_fine);
  CHECK(rk4_coarse / rk4_fine == Approx(16.0).epsilon(0.15));
  CHECK(euler_coarse / euler_fine == Approx(2.0).epsilon(0.15));
  CHECK(rk4_fine < 1e-3 * euler_fine);
}

TEST_CASE("kernel: a discrete model's rollout iterates its map", "[rollout][kernel]") {
  const auto map = DiscreteOscillator();
  const auto flow = Oscillator();
  ControlProblem p = TrackingProblem();
  const Eigen::VectorXd x0 = Eigen::Vector2d(0.05, 0.0);
  Eigen::MatrixXd u(20, 1);
  for (int k = 0; k < 20; ++k) u(k, 0) = std::sin(0.3 * k);
  // x_{k+1} = x_k + dt·f(x_k, u_k) is the continuous model's Euler step; whatever integrator is
  // asked for, a map is iterated.
  for (Integrator integrator : {Integrator::kEuler, Integrator::kRk4}) {
    const Eigen::MatrixXd a = Rollout(*map, p, x0, 0.0, u, integrator);
    const Eigen::MatrixXd b = Rollout(*flow, p, x0, 0.0, u, Integrator::kEuler);
    CHECK(test::MaxScaledDiff(a, b) < 1e-13);
  }
}

TEST_CASE("kernel: the same bits on one thread or two, on every path", "[rollout][kernel]") {
  for (const Case& c : Cases()) {
    const ActionTape tape = Draws(3001, 25, c.problem, 4);
    for (KernelIsa isa : kAllIsas) {
      if (!nn::KernelIsaAvailable(isa)) continue;
      CAPTURE(c.name, nn::KernelIsaName(isa));
      const Eigen::MatrixXd one =
          Costs(*c.model, c.problem, c.x0, tape, On(RolloutPath::kKernel, isa, 1));
      const Eigen::MatrixXd two =
          Costs(*c.model, c.problem, c.x0, tape, On(RolloutPath::kKernel, isa, 2));
      CHECK(SameBits(one, two));
    }
    const Eigen::MatrixXd one =
        Costs(*c.model, c.problem, c.x0, tape, On(RolloutPath::kGeneric, {}, 1));
    const Eigen::MatrixXd two =
        Costs(*c.model, c.problem, c.x0, tape, On(RolloutPath::kGeneric, {}, 2));
    CHECK(SameBits(one, two));
  }
}

TEST_CASE("kernel: draws fused into the rollout are the separate pass's, bit for bit",
          "[rollout][kernel][philox]") {
  const Case c = Cases()[0];
  Eigen::MatrixXd mean(30, 1), sd(30, 1);
  for (int k = 0; k < 30; ++k) {
    mean(k, 0) = std::sin(0.2 * k);
    sd(k, 0) = 0.5 + 0.05 * k;
  }
  for (int n : {1, 7, 64, 65, 1001}) {
    for (bool normal : {false, true}) {
      TapeDraws draws;
      draws.stream = {3, 7, normal ? 2u : 0u,
                      normal ? DrawPurpose::kNormalAction : DrawPurpose::kUniformAction};
      if (normal) {
        draws.mean = &mean;
        draws.stddev = &sd;
      }
      for (KernelIsa isa : kAllIsas) {
        if (!nn::KernelIsaAvailable(isa)) continue;
        CAPTURE(n, normal, nn::KernelIsaName(isa));
        ActionTape fused, separate;
        fused.Resize(n, 30, 1);
        separate.Resize(n, 30, 1);
        Eigen::MatrixXd a, b;
        RolloutWorkspace ws;
        const RolloutOptions o = On(RolloutPath::kAuto, isa, 2);
        DrawAndEvaluate(*c.model, c.problem, c.x0, 0.0, draws, &fused, Single(), o, &a, &ws);
        if (normal) {
          DrawNormal(draws.stream, mean, sd, c.problem, &separate, isa, 1);
        } else {
          DrawUniform(draws.stream, c.problem, &separate, isa, 1);
        }
        EvaluateBatch(*c.model, c.problem, c.x0, 0.0, ViewOf(separate), Single(), o, &b, &ws);
        CHECK(SameBits(a, b));
        bool same = true;
        for (int r = 0; r < n; ++r)
          same = same && SameBits(fused.Sequence(r), separate.Sequence(r));
        CHECK(same);
      }
    }
  }
}

TEST_CASE("kernel: a row's cost does not depend on the other rows", "[rollout][kernel]") {
  // Row 100 of 1001, alone, and within a partial block: the same bits.
  const Case c = Cases()[0];
  const ActionTape tape = Draws(1001, 30, c.problem, 8);
  ActionTape alone;
  alone.Resize(1, 30, 1);
  for (int k = 0; k < 30; ++k) alone.at(0, k, 0) = tape.at(100, k, 0);
  for (KernelIsa isa : kAllIsas) {
    if (!nn::KernelIsaAvailable(isa)) continue;
    CAPTURE(nn::KernelIsaName(isa));
    const Eigen::MatrixXd all =
        Costs(*c.model, c.problem, c.x0, tape, On(RolloutPath::kKernel, isa));
    const Eigen::MatrixXd one =
        Costs(*c.model, c.problem, c.x0, alone, On(RolloutPath::kKernel, isa));
    CHECK(std::memcmp(&all(100), &one(0), sizeof(double)) == 0);
  }
}

TEST_CASE("kernel: Rollout is the planner's rollout", "[rollout][kernel]") {
  for (const Case& c : Cases()) {
    for (Integrator integrator : {Integrator::kEuler, Integrator::kRk4}) {
      CAPTURE(c.name, IntegratorName(integrator));
      const ActionTape tape = Draws(5, 30, c.problem, 2);
      const Eigen::MatrixXd costs =
          Costs(*c.model, c.problem, c.x0, tape, On(RolloutPath::kAuto, {}, 1, integrator));
      for (int r = 0; r < 5; ++r) {
        const Eigen::MatrixXd u = tape.Sequence(r);
        const Eigen::MatrixXd xs = Rollout(*c.model, c.problem, c.x0, 0.35, u, integrator);
        REQUIRE(xs.rows() == 31);
        CHECK(xs.row(0) == c.x0.transpose());
        double cost = 0.0;
        for (int k = 0; k < 30; ++k) {
          cost += c.problem.cost.Evaluate(xs.row(k).transpose(), u.row(k).transpose(),
                                          0.35 + k * c.problem.dt);
        }
        CHECK(std::abs(cost - costs(r)) <= kTolerance * std::max(1.0, cost));
      }
    }
  }
}

TEST_CASE("kernel: Rollout agrees with stepping the model's Derivative", "[rollout][kernel]") {
  const Case c = Cases()[2];  // trig: sin/cos factors and angles
  Eigen::MatrixXd u(40, 1);
  for (int k = 0; k < 40; ++k) u(k, 0) = 3.0 * std::sin(0.2 * k);
  const Eigen::MatrixXd xs = Rollout(*c.model, c.problem, c.x0, 0.0, u);
  Eigen::MatrixXd x = c.x0.transpose(), xdot;
  ModelScratch scratch;
  for (int k = 0; k < 40; ++k) {
    c.model->Derivative(x, u.row(k), 0.0, &xdot, &scratch);
    x += c.problem.dt * xdot;
    ProjectAngles(c.problem.angles, &x);
    CAPTURE(k);
    CHECK(test::MaxScaledDiff(xs.row(k + 1), x) < 1e-12);
  }
}

TEST_CASE("kernel: the projection keeps the origin, projects huge pairs, keeps non-finite ones",
          "[rollout][kernel]") {
  // ċ = ṡ = 0, ẇ = u: the projection alone moves (c, s). Each start point against the generic
  // path (libm hypot and ÷), with and without an angle cost term reading the pair.
  const auto model = MakeSparse(Degree(1), {"c", "s", "w", "u"}, 3, [] {
    Eigen::MatrixXd c = Eigen::MatrixXd::Zero(3, 5);
    c(2, 4) = 1.0;
    return c;
  }());
  ControlProblem p = AngleProblem();
  const ActionTape tape = Draws(3, 10, p, 2);
  for (bool angle_cost : {true, false}) {
    if (!angle_cost)
      p.cost = Cost(
          {Term(CostTerm::Kind::kState, 0, 0.5, 1.0), Term(CostTerm::Kind::kState, 1, 0.0, 1.0)});
    for (const Eigen::Vector3d& x0 :
         {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1e200, 1e200, 0),
          Eigen::Vector3d(-3e-200, 4e-200, 1), Eigen::Vector3d(0.3, -0.4, 2),
          Eigen::Vector3d(kInf, 1, 0), Eigen::Vector3d(std::nan(""), 0.5, 0)}) {
      CAPTURE(angle_cost, x0.transpose());
      const Eigen::MatrixXd generic = Costs(*model, p, x0, tape, On(RolloutPath::kGeneric));
      for (KernelIsa isa : kAllIsas) {
        if (!nn::KernelIsaAvailable(isa)) continue;
        CAPTURE(nn::KernelIsaName(isa));
        CHECK(CostDiff(Costs(*model, p, x0, tape, On(RolloutPath::kKernel, isa)), generic) <
              kTolerance);
      }
      const Eigen::MatrixXd xs = Rollout(*model, p, x0, 0.0, tape.Sequence(0));
      const double r = std::hypot(xs(10, 0), xs(10, 1));
      const bool origin = x0(0) == 0.0 && x0(1) == 0.0;
      if (x0.head(2).allFinite() && !origin) {
        CHECK(r == Approx(1.0).epsilon(1e-14));
      } else if (origin) {
        CHECK(xs.row(10).head(2).norm() == 0.0);
      } else {
        CHECK_FALSE(std::isfinite(r));
      }
    }
  }
}

TEST_CASE("kernel: a state without a cost term that turns non-finite costs +inf",
          "[rollout][kernel]") {
  // ẋ₀ = 0 (scored), ẋ₁ = 1e308·x₁² (unscored) from x₁ = 1 under the continuous model; the map
  // x₁ ← 1e308·x₁²·u, x₀ ← x₀ forgets x₁ once u = 0 (row 1's last action), which must not hide
  // that the state was infinite.
  LibraryOptions lib;
  lib.terms = {"x1^2", "x1^2 * u"};
  Eigen::MatrixXd flow(2, 2), map(2, 2);
  flow << 0, 0, 1e308, 0;
  map << 0, 0, 0, 1e308;
  ControlProblem p;
  p.dt = 0.05;
  p.u_low = Eigen::VectorXd::Constant(1, 0.0);
  p.u_high = Eigen::VectorXd::Constant(1, 1.0);
  p.cost = Cost({Term(CostTerm::Kind::kState, 0, 0.0, 1.0)});
  ActionTape tape;
  tape.Resize(2, 6, 1);
  for (int k = 0; k < 6; ++k) {
    tape.at(0, k, 0) = 1.0;
    tape.at(1, k, 0) = k < 3 ? 1.0 : 0.0;
  }
  const Eigen::VectorXd x0 = Eigen::Vector2d(0.0, 1.0);
  for (ModelTime time : {ModelTime::kContinuous, ModelTime::kDiscrete}) {
    const auto model =
        MakeSparse(lib, {"x0", "x1", "u"}, 2, time == ModelTime::kContinuous ? flow : map, time);
    for (RolloutPath path : {RolloutPath::kKernel, RolloutPath::kGeneric}) {
      CAPTURE(time == ModelTime::kDiscrete, path == RolloutPath::kKernel);
      const Eigen::MatrixXd c = Costs(*model, p, x0, tape, On(path));
      CHECK(c(0) == kInf);
      CHECK(c(1) == kInf);
    }
  }
}

// ---- ensembles -----------------------------------------------------------------------------

std::shared_ptr<const SparseModel> PendulumEnsemble(int members) {
  std::vector<Eigen::MatrixXd> m;
  Eigen::MatrixXd mean = Eigen::MatrixXd::Zero(3, 15);
  for (int i = 0; i < members; ++i) {
    m.push_back(PendulumCoefficients(0.03, 100 + static_cast<uint64_t>(i)));
    mean += m.back() / members;
  }
  return MakeSparse(Degree(2), kPendulumVars, 3, mean, ModelTime::kContinuous, m);
}

TEST_CASE("ensembles: copies of members agree with the generic path, on one thread or two",
          "[rollout][kernel][ensemble]") {
  const auto model = PendulumEnsemble(5);
  const ControlProblem p = AngleProblem();
  const Eigen::VectorXd x0 = Eigen::Vector3d(std::cos(0.3), std::sin(0.3), 0.2);
  for (Uncertainty mode :
       {Uncertainty::kAggregate, Uncertainty::kTsInf, Uncertainty::kTs1, Uncertainty::kMeanStd}) {
    const UncertaintyBatch b =
        MakeUncertaintyBatch(mode, model->ensemble_size(), 7, {11, 3, 1, DrawPurpose::kMember});
    for (int n : {1, 65, 300}) {
      const ActionTape tape = Draws(n, 30, p, 5);
      CAPTURE(UncertaintyName(mode), n);
      for (Integrator integrator : {Integrator::kEuler, Integrator::kRk4}) {
        const Eigen::MatrixXd generic =
            Costs(*model, p, x0, tape, On(RolloutPath::kGeneric, {}, 1, integrator), b.batch);
        REQUIRE(generic.cols() == static_cast<Eigen::Index>(b.batch.members.size()));
        for (KernelIsa isa : kAllIsas) {
          if (!nn::KernelIsaAvailable(isa)) continue;
          CAPTURE(nn::KernelIsaName(isa), IntegratorName(integrator));
          const Eigen::MatrixXd one =
              Costs(*model, p, x0, tape, On(RolloutPath::kKernel, isa, 1, integrator), b.batch);
          const Eigen::MatrixXd two =
              Costs(*model, p, x0, tape, On(RolloutPath::kKernel, isa, 2, integrator), b.batch);
          CHECK(CostDiff(one, generic) < kTolerance);
          CHECK(SameBits(one, two));
        }
        const Eigen::MatrixXd two =
            Costs(*model, p, x0, tape, On(RolloutPath::kGeneric, {}, 2, integrator), b.batch);
        CHECK(SameBits(generic, two));
      }
    }
  }
}

TEST_CASE("ensembles: mass-matrix members and drawn members agree with the generic path",
          "[rollout][kernel][ensemble][mass_matrix]") {
  const auto model = MassCartpoleEnsemble();
  REQUIRE(model->kernel_form() != nullptr);  // kAuto rolls it out in the kernel
  const ControlProblem p = CartProblem(5, {AnglePair{2, 3}});
  const Eigen::VectorXd x0 =
      (Eigen::VectorXd(5) << 0.0, 0.2, std::cos(0.4), std::sin(0.4), -0.5).finished();
  for (Uncertainty mode : {Uncertainty::kTsInf, Uncertainty::kTs1, Uncertainty::kMeanStd}) {
    const UncertaintyBatch b =
        MakeUncertaintyBatch(mode, model->ensemble_size(), 5, {4, 1, 2, DrawPurpose::kMember});
    for (int n : {1, 65, 200}) {
      const ActionTape tape = Draws(n, 25, p, 9);
      for (Integrator integrator : {Integrator::kEuler, Integrator::kRk4}) {
        CAPTURE(UncertaintyName(mode), n, IntegratorName(integrator));
        const Eigen::MatrixXd generic =
            Costs(*model, p, x0, tape, On(RolloutPath::kGeneric, {}, 1, integrator), b.batch);
        CHECK(generic.allFinite());
        for (KernelIsa isa : kAllIsas) {
          if (!nn::KernelIsaAvailable(isa)) continue;
          CAPTURE(nn::KernelIsaName(isa));
          const Eigen::MatrixXd one =
              Costs(*model, p, x0, tape, On(RolloutPath::kKernel, isa, 1, integrator), b.batch);
          const Eigen::MatrixXd two =
              Costs(*model, p, x0, tape, On(RolloutPath::kKernel, isa, 2, integrator), b.batch);
          CHECK(CostDiff(one, generic) < kTolerance);
          CHECK(SameBits(one, two));
        }
      }
    }
  }
}

TEST_CASE("ensembles: a fixed-member copy is that member's own rollout", "[rollout][ensemble]") {
  const auto model = PendulumEnsemble(4);
  const ControlProblem p = AngleProblem();
  const Eigen::VectorXd x0 = Eigen::Vector3d(1.0, 0.0, 0.5);
  const ActionTape tape = Draws(200, 20, p, 6);
  RolloutBatch b;
  b.members = {2, kAggregateMember, 0};
  const Eigen::MatrixXd costs = Costs(*model, p, x0, tape, On(RolloutPath::kAuto), b);
  CHECK(SameBits(costs.col(0), Costs(model->member(2), p, x0, tape, On(RolloutPath::kAuto))));
  CHECK(SameBits(costs.col(1), Costs(*model, p, x0, tape, On(RolloutPath::kAuto))));
  CHECK(SameBits(costs.col(2), Costs(model->member(0), p, x0, tape, On(RolloutPath::kAuto))));
}

TEST_CASE("ensembles: ts1 redraws members per row and step", "[rollout][ensemble]") {
  // Members that differ only in the actuator gain: a row's cost through drawn members lies
  // between the extremes and the particles differ from each other.
  std::vector<Eigen::MatrixXd> m;
  for (double gain : {0.5, 1.0, 2.0}) {
    Eigen::MatrixXd c = PendulumCoefficients(0.0, 1);
    c(2, Column(FeatureLibrary(Degree(2), kPendulumVars), "u")) = gain;
    m.push_back(c);
  }
  const auto model = MakeSparse(Degree(2), kPendulumVars, 3, m[1], ModelTime::kContinuous, m);
  const ControlProblem p = AngleProblem();
  const UncertaintyBatch b =
      MakeUncertaintyBatch(Uncertainty::kTs1, 3, 4, {1, 0, 0, DrawPurpose::kMember});
  const ActionTape tape = Draws(50, 30, p, 1);
  const Eigen::VectorXd x0 = Eigen::Vector3d(1.0, 0.0, 0.0);
  const Eigen::MatrixXd costs = Costs(*model, p, x0, tape, On(RolloutPath::kAuto), b.batch);
  RolloutBatch fixed;
  fixed.members = {0, 1, 2};
  const Eigen::MatrixXd members = Costs(*model, p, x0, tape, On(RolloutPath::kAuto), fixed);
  int differ = 0;
  for (int i = 0; i < 50; ++i) {
    differ += costs(i, 0) != costs(i, 1);
    for (int s = 0; s < 4; ++s) {
      CHECK(costs(i, s) != members(i, 0));  // never all-weak, never all-strong, never all-nominal
      CHECK(costs(i, s) != members(i, 2));
    }
  }
  CHECK(differ == 50);
}

TEST_CASE("ensembles: the copies and weights of each mode", "[ensemble]") {
  const DrawStream d{1, 2, 3, DrawPurpose::kMember};
  UncertaintyBatch b = MakeUncertaintyBatch(Uncertainty::kTsInf, 5, 7, d);
  CHECK(b.batch.members == std::vector<int>{0, 1, 2, 3, 4});
  CHECK(b.weights == std::vector<double>{2, 2, 1, 1, 1});  // particles 0–6 mod 5
  b = MakeUncertaintyBatch(Uncertainty::kTsInf, 20, 3, d);
  CHECK(b.batch.members == std::vector<int>{0, 1, 2});
  CHECK(b.weights == std::vector<double>{1, 1, 1});
  b = MakeUncertaintyBatch(Uncertainty::kTs1, 5, 3, d);
  CHECK(b.batch.members == std::vector<int>{kDrawnMember, kDrawnMember, kDrawnMember});
  b = MakeUncertaintyBatch(Uncertainty::kMeanStd, 4, 9, d);
  CHECK(b.batch.members == std::vector<int>{0, 1, 2, 3});
  b = MakeUncertaintyBatch(Uncertainty::kTsInf, 0, 9, d);  // a single model
  CHECK(b.mode == Uncertainty::kAggregate);
  CHECK(b.batch.members == std::vector<int>{kAggregateMember});
}

TEST_CASE("ensembles: aggregation and the divergence policies", "[ensemble]") {
  const DrawStream d;
  Eigen::MatrixXd c(3, 3);
  c << 1, 2, 6,    //
      1, kInf, 3,  //
      kInf, kInf, kInf;
  Eigen::VectorXd out;
  UncertaintyBatch tsinf = MakeUncertaintyBatch(Uncertainty::kTsInf, 3, 4, d);  // weights 2, 1, 1
  AggregateCosts(c, tsinf, 0.0, DivergencePolicy::kAnyDiverged, &out);
  CHECK(out(0) == Approx((2 * 1 + 2 + 6) / 4.0));
  CHECK(out(1) == kInf);
  CHECK(out(2) == kInf);
  AggregateCosts(c, tsinf, 0.0, DivergencePolicy::kDropDiverged, &out);
  CHECK(out(1) == Approx((2 * 1 + 3) / 3.0));
  CHECK(out(2) == kInf);
  UncertaintyBatch ms = MakeUncertaintyBatch(Uncertainty::kMeanStd, 3, 1, d);
  AggregateCosts(c, ms, 2.0, DivergencePolicy::kAnyDiverged, &out);
  const double mean = 3.0, sd = std::sqrt((4.0 + 1.0 + 9.0) / 3.0);
  CHECK(out(0) == Approx(mean + 2.0 * sd));
  CHECK(out(1) == kInf);
  AggregateCosts(c, ms, 1.0, DivergencePolicy::kDropDiverged, &out);
  CHECK(out(1) == Approx(2.0 + 1.0));
}

TEST_CASE("ensembles: identical members plan exactly as the aggregate model",
          "[ensemble][planner]") {
  const Eigen::MatrixXd xi = PendulumCoefficients(0.02, 4);
  const auto single = MakeSparse(Degree(2), kPendulumVars, 3, xi);
  const auto ensemble = MakeSparse(Degree(2), kPendulumVars, 3, xi, ModelTime::kContinuous,
                                   std::vector<Eigen::MatrixXd>(6, xi));
  const ControlProblem p = AngleProblem();
  const Eigen::VectorXd x0 = Eigen::Vector3d(1.0, 0.0, 0.1);
  for (auto kind : SamplingPlannerKinds()) {
    for (Uncertainty mode : {Uncertainty::kTsInf, Uncertainty::kTs1, Uncertainty::kMeanStd}) {
      CAPTURE(PlannerKindName(kind), UncertaintyName(mode));
      PlannerOptions o;
      o.kind = kind;
      o.population = 200;
      o.horizon = 15;
      o.cem.iterations = 3;
      o.particles = 4;
      PlannerOptions e = o;
      e.uncertainty = mode;
      auto a = MakePlanner(o), b = MakePlanner(e);
      for (int step = 0; step < 3; ++step) {
        const PlanResult ra = a->Plan(*single, p, x0, 0.05 * step);
        const PlanResult rb = b->Plan(*ensemble, p, x0, 0.05 * step);
        CHECK(SameBits(ra.plan, rb.plan));
        CHECK(ra.expected_cost == Approx(rb.expected_cost).epsilon(1e-14));
      }
    }
  }
}

// ---- planners on every path ----------------------------------------------------------------

struct IsaGuard {
  IsaGuard() : saved(nn::ActiveKernelIsa()) {}
  ~IsaGuard() { nn::SetActiveKernelIsa(saved); }
  KernelIsa saved;
};

TEST_CASE("planners: every path chooses the portable path's actions", "[planner][kernel]") {
  IsaGuard guard;
  const Case c = Cases()[0];
  for (auto kind : SamplingPlannerKinds()) {
    PlannerOptions o;
    o.kind = kind;
    o.population = 1000;
    o.horizon = 30;
    o.seed = 12;
    std::vector<PlanResult> portable;
    REQUIRE(nn::SetActiveKernelIsa(KernelIsa::kBaseline));
    auto base = MakePlanner(o);
    for (int step = 0; step < 4; ++step)
      portable.push_back(base->Plan(*c.model, c.problem, c.x0, 0.05 * step));
    for (KernelIsa isa : kAllIsas) {
      if (!nn::SetActiveKernelIsa(isa)) continue;
      CAPTURE(PlannerKindName(kind), nn::KernelIsaName(isa));
      auto planner = MakePlanner(o);
      for (int step = 0; step < 4; ++step) {
        const PlanResult r = planner->Plan(*c.model, c.problem, c.x0, 0.05 * step);
        CAPTURE(step);
        CHECK(test::MaxScaledDiff(r.plan, portable[static_cast<size_t>(step)].plan) < 1e-6);
        CHECK(r.expected_cost ==
              Approx(portable[static_cast<size_t>(step)].expected_cost).epsilon(kTolerance));
      }
    }
  }
}

TEST_CASE("kernel: the terminal states are the states after the last action, on every path",
          "[rollout][kernel]") {
  for (const Case& c : Cases()) {
    const ActionTape tape = Draws(70, 12, c.problem, 3);
    RolloutBatch b = Single();
    Eigen::MatrixXd costs, plain, generic, terminal;
    RolloutWorkspace ws;
    EvaluateBatch(*c.model, c.problem, c.x0, 0.0, ViewOf(tape), b, On(RolloutPath::kGeneric),
                  &costs, &ws, &generic);
    EvaluateBatch(*c.model, c.problem, c.x0, 0.0, ViewOf(tape), b, On(RolloutPath::kGeneric),
                  &plain, &ws);
    CAPTURE(c.name);
    CHECK(SameBits(costs, plain));  // asking for them changes no cost of a finite rollout
    REQUIRE(generic.rows() == 70);
    for (int r : {0, 33, 69}) {
      const Eigen::MatrixXd states = Rollout(*c.model, c.problem, c.x0, 0.0, tape.Sequence(r));
      CHECK(test::MaxScaledDiff(generic.row(r), states.bottomRows(1)) < 1e-12);
    }
    for (KernelIsa isa : kAllIsas) {
      if (!nn::KernelIsaAvailable(isa)) continue;
      CAPTURE(nn::KernelIsaName(isa));
      EvaluateBatch(*c.model, c.problem, c.x0, 0.0, ViewOf(tape), b, On(RolloutPath::kKernel, isa),
                    &costs, &ws, &terminal);
      CHECK(test::MaxScaledDiff(terminal, generic) < 1e-9);
    }
  }
}

// −w·(first state): a terminal cost that prefers a large first state; with_gradient: it tells
// iLQR its gradient.
class LinearTerminal final : public TerminalCost {
 public:
  explicit LinearTerminal(double w, bool with_gradient = true) : w_(w), grad_(with_gradient) {}
  void Evaluate(const Eigen::MatrixXd& x, Eigen::VectorXd* cost) const override {
    *cost = -w_ * x.col(0);
  }
  bool Gradient(const Eigen::VectorXd& x, Eigen::VectorXd* g) const override {
    *g = Eigen::VectorXd::Zero(x.size());
    (*g)(0) = -w_;
    return grad_;
  }

 private:
  double w_;
  bool grad_;
};

TEST_CASE("planners: a guide's terminal cost is in every sequence's cost for that plan only",
          "[planner]") {
  const Case c = Cases()[0];
  for (const PlannerKindRow& row : PlannerKinds()) {
    const PlannerOptions::Kind kind = row.kind;
    CAPTURE(row.name);
    PlannerOptions o;
    o.kind = kind;
    o.population = 300;
    o.horizon = 15;
    o.seed = 5;
    o.ilqr.iterations = 5;
    auto planner = MakePlanner(o);
    planner->Guide(Eigen::MatrixXd(), std::make_shared<const LinearTerminal>(50.0));
    const PlanResult guided = planner->Plan(*c.model, c.problem, c.x0, 0.0);
    std::vector<Eigen::MatrixXd> steps;
    for (int k = 0; k < guided.plan.rows(); ++k) steps.push_back(guided.plan.row(k));
    Eigen::VectorXd stage;
    Eigen::MatrixXd last;
    RolloutWorkspace ws;
    EvaluateSequences(*c.model, c.problem, c.x0, 0.0, steps, &stage, &ws, o.integrator, &last);
    CHECK(guided.expected_cost == Approx(stage(0) - 50.0 * last(0, 0)).epsilon(1e-12));
    // The next plan has none again.
    const PlanResult plain = planner->Plan(*c.model, c.problem, c.x0, 0.05);
    steps.clear();
    for (int k = 0; k < plain.plan.rows(); ++k) steps.push_back(plain.plan.row(k));
    EvaluateSequences(*c.model, c.problem, c.x0, 0.05, steps, &stage, &ws, o.integrator);
    CHECK(plain.expected_cost == Approx(stage(0)).epsilon(1e-12));
  }
}

TEST_CASE("ilqr: a terminal cost's gradient starts the backward pass", "[planner][ilqr]") {
  // The pendulum from near the bottom, its stage cost asking for the top: a terminal cost that
  // rewards cos θ at the horizon pulls the other way. Told the gradient, iLQR finds a cheaper
  // plan for the whole cost than with the value alone (its line search only accepts what the
  // backward pass proposes).
  const Case c = Cases()[0];
  PlannerOptions o;
  o.kind = PlannerOptions::Kind::kIlqr;
  o.horizon = 20;
  o.ilqr.iterations = 10;
  auto with = MakePlanner(o), without = MakePlanner(o);
  with->Guide(Eigen::MatrixXd(), std::make_shared<const LinearTerminal>(200.0, true));
  without->Guide(Eigen::MatrixXd(), std::make_shared<const LinearTerminal>(200.0, false));
  const PlanResult a = with->Plan(*c.model, c.problem, c.x0, 0.0);
  const PlanResult b = without->Plan(*c.model, c.problem, c.x0, 0.0);
  CAPTURE(a.expected_cost, b.expected_cost, a.states(o.horizon, 0), b.states(o.horizon, 0));
  CHECK(a.expected_cost < b.expected_cost);
  CHECK(a.states(o.horizon, 0) > b.states(o.horizon, 0));
}

TEST_CASE("planners: the same bits on one thread or two, with ensembles too", "[planner][kernel]") {
  struct Guard {
    ~Guard() { SetRolloutThreads(0); }
  } guard;
  const auto ensemble = PendulumEnsemble(5);
  const ControlProblem p = AngleProblem();
  const Eigen::VectorXd x0 = Eigen::Vector3d(1.0, 0.0, 0.0);
  for (auto kind : SamplingPlannerKinds()) {
    for (Uncertainty mode : {Uncertainty::kAggregate, Uncertainty::kTsInf, Uncertainty::kTs1}) {
      CAPTURE(PlannerKindName(kind), UncertaintyName(mode));
      PlannerOptions o;
      o.kind = kind;
      o.population = 700;
      o.horizon = 20;
      o.uncertainty = mode;
      o.particles = 3;
      auto one = MakePlanner(o), two = MakePlanner(o);
      for (int step = 0; step < 3; ++step) {
        SetRolloutThreads(1);
        const PlanResult a = one->Plan(*ensemble, p, x0, 0.05 * step);
        SetRolloutThreads(2);
        const PlanResult b = two->Plan(*ensemble, p, x0, 0.05 * step);
        CHECK(SameBits(a.plan, b.plan));
        CHECK(std::memcmp(&a.expected_cost, &b.expected_cost, sizeof(double)) == 0);
      }
    }
  }
}

// ---- the vector math on the kernel's ranges ------------------------------------------------

// |got − want| in units in the last place of want (as a double).
double Ulps(double got, long double want) {
  const double w = static_cast<double>(want);
  if (w == 0.0) return got == 0.0 ? 0.0 : kInf;
  int e = 0;
  std::frexp(w, &e);
  const long double ulp = std::ldexp(1.0L, e - 53);
  return static_cast<double>(std::fabs(static_cast<long double>(got) - want) / ulp);
}

// The same in units of the last place of want as a float.
double FloatUlps(double got, double want) {
  const float w = static_cast<float>(want);
  if (w == 0.0f) return got == 0.0 ? 0.0 : kInf;
  int e = 0;
  std::frexp(w, &e);
  return std::abs(got - want) / std::ldexp(1.0, e - 24);
}

// sin(πx) and cos(πx) to long double accuracy also near their zeros: x − n and ½ − |x − n| are
// exact in double, so the multiplication by π is the only rounding before sinl.
constexpr long double kPiL = 3.141592653589793238462643383279502884L;
long double SinPi(double x) {
  const double n = std::nearbyint(x), r = x - n;
  const long double s = std::sin(kPiL * r);
  return std::fmod(n, 2.0) != 0.0 ? -s : s;
}
long double CosPi(double x) {
  const double n = std::nearbyint(x), t = 0.5 - std::abs(x - n);
  const long double c = std::sin(kPiL * t);
  return std::fmod(n, 2.0) != 0.0 ? -c : c;
}

TEST_CASE("vector math: SLEEF's accuracy on the kernel's ranges", "[kernel][math]") {
  Rng rng(17);
  const int n = 20000;
  std::vector<double> x(n), y(n), out(n), out2(n);
  for (KernelIsa isa : kAllIsas) {
    if (!nn::KernelIsaAvailable(isa)) continue;
    const rollout::IsaKernels& k = KernelsFor(isa);
    CAPTURE(nn::KernelIsaName(isa));

    // atan2 of angle pairs: points around the unit circle (and off it, as Euler leaves them),
    // and near the axes, where the quadrant logic lives. Bound 3.5 ulp.
    for (int i = 0; i < n; ++i) {
      const double a = rng.Uniform(-M_PI, M_PI), r = rng.Uniform(0.3, 3.0);
      x[i] = r * std::cos(a);
      y[i] = r * std::sin(a);
      if (i % 10 == 0) x[i] = rng.Uniform(-1e-8, 1e-8);
      if (i % 10 == 1) y[i] = rng.Uniform(-1e-8, 1e-8);
    }
    k.math(rollout::MathFunction::kAtan2, y.data(), x.data(), out.data(), nullptr, n);
    double worst = 0;
    for (int i = 0; i < n; ++i)
      worst = std::max(worst, Ulps(out[i], std::atan2(static_cast<long double>(y[i]),
                                                      static_cast<long double>(x[i]))));
    CHECK(worst <= 3.5);

    // sin and cos of library factors: states and actions, |x| up to 50. Bound 1 ulp.
    for (int i = 0; i < n; ++i) x[i] = i % 2 ? rng.Uniform(-50.0, 50.0) : rng.Uniform(-4.0, 4.0);
    k.math(rollout::MathFunction::kSinCos, x.data(), nullptr, out.data(), out2.data(), n);
    double ws = 0, wc = 0;
    for (int i = 0; i < n; ++i) {
      ws = std::max(ws, Ulps(out[i], std::sin(static_cast<long double>(x[i]))));
      wc = std::max(wc, Ulps(out2[i], std::cos(static_cast<long double>(x[i]))));
    }
    CHECK(ws <= 1.0);
    CHECK(wc <= 1.0);
    k.math(rollout::MathFunction::kSin, x.data(), nullptr, out.data(), nullptr, n);
    ws = 0;
    for (int i = 0; i < n; ++i)
      ws = std::max(ws, Ulps(out[i], std::sin(static_cast<long double>(x[i]))));
    CHECK(ws <= 1.0);
    k.math(rollout::MathFunction::kCos, x.data(), nullptr, out.data(), nullptr, n);
    wc = 0;
    for (int i = 0; i < n; ++i)
      wc = std::max(wc, Ulps(out[i], std::cos(static_cast<long double>(x[i]))));
    CHECK(wc <= 1.0);

    // √ of c² + s² (exact: the IEEE operation), hypot far from the circle (0.5001 ulp).
    for (int i = 0; i < n; ++i) {
      x[i] = std::ldexp(rng.Uniform(0.5, 1.0), static_cast<int>(rng.Uniform(-1000, 1000)));
      y[i] = std::ldexp(rng.Uniform(-1.0, 1.0), static_cast<int>(rng.Uniform(-1000, 1000)));
    }
    k.math(rollout::MathFunction::kSqrt, x.data(), nullptr, out.data(), nullptr, n);
    int inexact = 0;
    for (int i = 0; i < n; ++i) inexact += out[i] != std::sqrt(x[i]);
    CHECK(inexact == 0);
    k.math(rollout::MathFunction::kHypot, x.data(), y.data(), out.data(), nullptr, n);
    worst = 0;
    for (int i = 0; i < n; ++i)
      worst = std::max(worst, Ulps(out[i], std::hypot(static_cast<long double>(x[i]),
                                                      static_cast<long double>(y[i]))));
    CHECK(worst <= 0.5001);

    // rint of the angle wrap's quotient: exact, halves to even.
    for (int i = 0; i < n; ++i)
      x[i] = i % 3 ? rng.Uniform(-3.0, 3.0) : 0.5 * static_cast<int>(rng.Uniform(-9, 9));
    k.math(rollout::MathFunction::kRint, x.data(), nullptr, out.data(), nullptr, n);
    int wrong = 0;
    for (int i = 0; i < n; ++i) wrong += out[i] != std::nearbyint(x[i]);
    CHECK(wrong == 0);

    // Box-Muller, in float: log of ((w >> 9) + ½)·2⁻²³ and sincospi of twice another, 3.5
    // float ulps.
    for (int i = 0; i < n; ++i) x[i] = WordToOpenUnitF(static_cast<uint32_t>(rng.NextU64()));
    x[0] = WordToOpenUnitF(0);
    x[1] = WordToOpenUnitF(0xffffffffu);
    k.math(rollout::MathFunction::kLogF, x.data(), nullptr, out.data(), nullptr, n);
    worst = 0;
    for (int i = 0; i < n; ++i) worst = std::max(worst, FloatUlps(out[i], std::log(x[i])));
    CHECK(worst <= 3.5);
    for (int i = 0; i < n; ++i) x[i] *= 2.0;
    k.math(rollout::MathFunction::kSinCosPiF, x.data(), nullptr, out.data(), out2.data(), n);
    ws = wc = 0;
    for (int i = 0; i < n; ++i) {
      ws = std::max(ws, FloatUlps(out[i], static_cast<double>(SinPi(x[i]))));
      wc = std::max(wc, FloatUlps(out2[i], static_cast<double>(CosPi(x[i]))));
    }
    CHECK(ws <= 3.5);
    CHECK(wc <= 3.5);
  }
}

TEST_CASE("vector math: the angle wrap matches WrapAngle's square", "[kernel][math]") {
  // The angle term for targets across (−2π, 2π] at points all around the circle, on every path,
  // against the generic path's atan2 and remainder.
  const auto model = MakeSparse(Degree(1), {"c", "s", "u"}, 2, Eigen::MatrixXd::Zero(2, 4));
  ControlProblem p;
  p.dt = 0.05;
  p.u_low = Eigen::VectorXd::Constant(1, -1.0);
  p.u_high = Eigen::VectorXd::Constant(1, 1.0);
  ActionTape tape = Draws(1, 1, p, 1);
  for (double target : {0.0, M_PI, -M_PI, 2.5, -3.0, 6.0, -6.2}) {
    CostTerm angle = Term(CostTerm::Kind::kAngle, 0, target, 1.0);
    angle.sin_index = 1;
    p.cost = Cost({angle});
    for (int i = 0; i < 64; ++i) {
      const double a = -M_PI + 2 * M_PI * i / 64.0 + 1e-3;
      const Eigen::VectorXd x0 = Eigen::Vector2d(std::cos(a), std::sin(a));
      const double want = p.cost.Evaluate(x0, Eigen::VectorXd::Zero(1), 0.0);
      for (KernelIsa isa : kAllIsas) {
        if (!nn::KernelIsaAvailable(isa)) continue;
        const Eigen::MatrixXd c = Costs(*model, p, x0, tape, On(RolloutPath::kKernel, isa));
        CAPTURE(target, a, nn::KernelIsaName(isa));
        CHECK(std::abs(c(0) - want) <= 1e-14 * std::max(1.0, want));
      }
    }
  }
}

TEST_CASE("kernel switch: SINDYRL_KERNEL's path is one the CPU has", "[kernel]") {
  CHECK(nn::KernelIsaAvailable(nn::ActiveKernelIsa()));
  CHECK(&KernelsFor(KernelIsa::kBaseline) != nullptr);
  // A path the CPU lacks runs the portable kernels.
  for (KernelIsa isa : kAllIsas) {
    if (!nn::KernelIsaAvailable(isa)) CHECK(&KernelsFor(isa) == &KernelsFor(KernelIsa::kBaseline));
  }
}

}  // namespace
}  // namespace sindyrl
