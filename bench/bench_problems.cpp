#include "bench_problems.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "mechanics/mass_matrix_model.hpp"
#include "model/nn_model.hpp"
#include "model/sparse_model.hpp"

namespace sindyrl::bench {
namespace {

constexpr double kDt = 0.05;

std::shared_ptr<const SparseModel> MakeSparse(const LibraryOptions& lib,
                                              const std::vector<std::string>& vars, int nx,
                                              Eigen::MatrixXd coef) {
  FeatureLibrary library(lib, vars);
  if (coef.cols() != library.size()) throw std::logic_error("bench: wrong coefficient count");
  FitResult fit;
  fit.coefficients = std::move(coef);
  fit.support = (fit.coefficients.array() != 0.0).matrix();
  fit.nonzero = static_cast<int>(fit.support.count());
  fit.rmse = Eigen::VectorXd::Zero(nx);
  return std::make_shared<const SparseModel>(ModelKind::kSindy, std::move(library), nx,
                                             static_cast<int>(vars.size()) - nx, std::move(fit));
}

LibraryOptions Degree(int d) {
  LibraryOptions lib;
  lib.polynomial_degree = d;
  return lib;
}

CostTerm Term(CostTerm::Kind kind, int index, double target, double weight) {
  CostTerm t;
  t.kind = kind;
  t.index = index;
  t.target = target;
  t.weight = weight;
  return t;
}

ControlProblem PendulumProblem() {
  ControlProblem p;
  p.dt = kDt;
  p.u_low = Eigen::VectorXd::Constant(1, -4.0);
  p.u_high = Eigen::VectorXd::Constant(1, 4.0);
  p.angles = {AnglePair{0, 1}};
  CostTerm angle = Term(CostTerm::Kind::kAngle, 0, M_PI, 1.0);
  angle.sin_index = 1;
  p.cost = Cost({angle, Term(CostTerm::Kind::kState, 2, 0.0, 0.1),
                 Term(CostTerm::Kind::kAction, 0, 0.0, 0.001)});
  return p;
}

// θ̈ = −0.1·θ̇ − 9.81·sin θ + u.
Eigen::Vector2d PendulumRate(const Eigen::Vector2d& s, double u) {
  return {s(1), -0.1 * s(1) - 9.81 * std::sin(s(0)) + u};
}

Eigen::Vector2d Rk4(const Eigen::Vector2d& s, double u, double dt, int substeps) {
  Eigen::Vector2d x = s;
  const double h = dt / substeps;
  for (int i = 0; i < substeps; ++i) {
    const Eigen::Vector2d k1 = PendulumRate(x, u), k2 = PendulumRate(x + 0.5 * h * k1, u),
                          k3 = PendulumRate(x + 0.5 * h * k2, u), k4 = PendulumRate(x + h * k3, u);
    x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return x;
}

}  // namespace

PlanCase PendulumCase() {
  // Features: 1 c s w u c² cs cw cu s² sw su w² wu u² (c = cos_th, s = sin_th, w = thdot).
  Eigen::MatrixXd coef = Eigen::MatrixXd::Zero(3, 15);
  coef(0, 10) = -1.0;  // (cos_th)' = −sin_th thdot
  coef(1, 7) = 1.0;    // (sin_th)' = cos_th thdot
  coef(2, 2) = -9.81;  // (thdot)' = −9.81 sin_th − 0.1 thdot + u
  coef(2, 3) = -0.1;
  coef(2, 4) = 1.0;
  PlanCase c;
  c.name = "pendulum";
  c.model = MakeSparse(Degree(2), {"cos_th", "sin_th", "thdot", "u"}, 3, coef);
  c.problem = PendulumProblem();
  c.x0 = Eigen::Vector3d(std::cos(0.1), std::sin(0.1), 0.05);
  c.flops_per_eval = KernelFlops(*c.model);
  return c;
}

PlanCase OscillatorCase() {
  // Features: 1 p v u p² pv pu v² vu u².
  Eigen::MatrixXd coef = Eigen::MatrixXd::Zero(2, 10);
  coef(0, 2) = 1.0;
  coef(1, 1) = -2.0;
  coef(1, 2) = -0.3;
  coef(1, 3) = 1.0;
  PlanCase c;
  c.name = "oscillator";
  c.model = MakeSparse(Degree(2), {"p", "v", "u"}, 2, coef);
  c.problem.dt = kDt;
  c.problem.u_low = Eigen::VectorXd::Constant(1, -4.0);
  c.problem.u_high = Eigen::VectorXd::Constant(1, 4.0);
  CostTerm track = Term(CostTerm::Kind::kStateReference, 0, 0.0, 1.0);
  track.reference.period = 10.0;
  c.problem.cost = Cost({track, Term(CostTerm::Kind::kAction, 0, 0.0, 0.01)});
  c.x0 = Eigen::Vector2d(0.05, 0.0);
  c.flops_per_eval = KernelFlops(*c.model);
  return c;
}

PlanCase CartpoleMassMatrixCase() {
  Mechanics m;
  m.coordinates = {Coordinate{0, std::nullopt}, Coordinate{-1, AnglePair{2, 3}}};
  m.velocities = {1, 4};
  const auto b = std::make_shared<const MassMatrixBasis>(
      m, std::vector<std::string>{"x", "x_dot", "cos_th", "sin_th", "thdot"},
      std::vector<std::string>{"u"});
  auto column = [](const FeatureLibrary& lib, const std::string& name) {
    const std::vector<std::string> n = lib.names();
    return static_cast<int>(std::find(n.begin(), n.end(), name) - n.begin());
  };
  const int k = b->trig_size();
  Eigen::MatrixXd mass = Eigen::MatrixXd::Zero(2, 2 * k);
  mass(0, k + column(b->trig(), "cos_th")) = 0.125;
  mass(1, column(b->trig(), "cos_th")) = 3.0;
  FitResult fit;
  fit.coefficients = Eigen::MatrixXd::Zero(5, b->force_size());
  Eigen::MatrixXd& f = fit.coefficients;
  f(0, b->force_index_velocity(0, 0)) = 1.0;  // the kinematic rows, exact
  f(2, b->force_index_velocity(b->trig_sin(1), 1)) = -1.0;
  f(3, b->force_index_velocity(b->trig_cos(1), 1)) = 1.0;
  f(1, column(b->force(), "u")) = 1.0;
  f(1, column(b->force(), "x_dot")) = -0.1;
  f(1, column(b->force(), "sin_th thdot^2")) = 0.125;
  f(4, column(b->force(), "sin_th")) = -29.46;
  fit.support = (f.array() != 0.0).matrix();
  fit.nonzero = static_cast<int>(fit.support.count());
  fit.rmse = Eigen::VectorXd::Zero(5);
  PlanCase c;
  c.name = "cartpole-mm";
  c.model = std::make_shared<const MassMatrixModel>(ModelKind::kSindy, b, mass, std::move(fit));
  c.problem.dt = kDt;
  c.problem.u_low = Eigen::VectorXd::Constant(1, -10.0);
  c.problem.u_high = Eigen::VectorXd::Constant(1, 10.0);
  c.problem.angles = {AnglePair{2, 3}};
  CostTerm angle = Term(CostTerm::Kind::kAngle, 2, 0.0, 1.0);
  angle.sin_index = 3;
  c.problem.cost = Cost({Term(CostTerm::Kind::kState, 0, 0.0, 1.0), angle,
                         Term(CostTerm::Kind::kAction, 0, 0.0, 0.001)});
  c.x0 = (Eigen::VectorXd(5) << 0.0, 0.0, std::cos(3.0), std::sin(3.0), 0.1).finished();
  return c;
}

double KernelFlops(const DynamicsModel& model) {
  const auto* sparse = dynamic_cast<const SparseModel*>(&model);
  if (sparse == nullptr) return 0.0;
  const SparseProgram& p = sparse->program();
  double flops = 2.0 * static_cast<double>(p.nonzeros.size()) + 2.0 * p.nx;
  for (const SparseOp& op : p.ops) flops += op.kind == SparseOp::kMul ? 1 : 0;
  for (const SparseOutput& o : p.outputs) flops += o.bias != 0.0 ? 1 : 0;
  return flops;
}

namespace {

std::vector<Eigen::MatrixXd> EnsembleMembers(int members) {
  const PlanCase truth = PendulumCase();
  const Eigen::MatrixXd xi = static_cast<const SparseModel&>(*truth.model).coefficients();
  std::vector<Eigen::MatrixXd> out;
  for (int m = 0; m < members; ++m) {
    Rng rng(1000 + static_cast<uint64_t>(m));
    Eigen::MatrixXd c = xi;
    for (Eigen::Index i = 0; i < c.size(); ++i) {
      if (c(i) != 0.0) {
        c(i) *= 1.0 + rng.Normal(0.0, 0.02);
      } else if (rng.Uniform() < 0.2) {
        c(i) = rng.Normal(0.0, 0.01);
      }
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace

PlanCase EnsemblePendulumCase(int members) {
  PlanCase c = PendulumCase();
  const std::vector<Eigen::MatrixXd> m = EnsembleMembers(members);
  Eigen::MatrixXd mean = Eigen::MatrixXd::Zero(m[0].rows(), m[0].cols());
  for (const Eigen::MatrixXd& x : m) mean += x / members;
  const auto& truth = static_cast<const SparseModel&>(*c.model);
  FitResult fit;
  fit.coefficients = mean;
  fit.support = (mean.array() != 0.0).matrix();
  fit.rmse = Eigen::VectorXd::Zero(3);
  c.model =
      std::make_shared<const SparseModel>(ModelKind::kSindy, truth.library(), 3, 1, std::move(fit),
                                          std::vector<std::string>{}, ModelTime::kContinuous, m);
  c.name = "pendulum-ensemble" + std::to_string(members);
  c.flops_per_eval = KernelFlops(static_cast<const SparseModel&>(*c.model).sparse_member(0));
  return c;
}

PlanCase EnsembleMemberCase(int members) {
  PlanCase c = EnsemblePendulumCase(members);
  const auto& e = static_cast<const SparseModel&>(*c.model);
  c.model = std::shared_ptr<const DynamicsModel>(c.model, &e.sparse_member(0));
  c.name = "pendulum-member";
  return c;
}

double NnFlops(const NnModel& model) {
  double flops = 0;
  const std::vector<int> sizes = model.network().sizes();
  for (size_t l = 1; l < sizes.size(); ++l) flops += 2.0 * sizes[l - 1] * sizes[l];
  return flops;
}

PlanCase PendulumNnCase() {
  const std::vector<Transition> data = PendulumTransitions(2000, 0.01, 7);
  TransitionBatch window;
  const Eigen::Index n = static_cast<Eigen::Index>(data.size());
  window.x.resize(n, 3);
  window.u.resize(n, 1);
  window.x_next.resize(n, 3);
  window.t.setZero(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    window.x.row(i) = data[static_cast<size_t>(i)].x.transpose();
    window.u.row(i) = data[static_cast<size_t>(i)].u.transpose();
    window.x_next.row(i) = data[static_cast<size_t>(i)].x_next.transpose();
  }
  NnOptions options;
  options.first_steps = 300;  // enough for a sensible network; planning cost does not care
  NnTrainer trainer(3, 1, options);
  std::shared_ptr<const NnModel> model = trainer.Fit(window, kDt);
  PlanCase c;
  c.name = "pendulum-nn";
  c.flops_per_eval = NnFlops(*model);
  c.model = std::move(model);
  c.problem = PendulumProblem();
  c.x0 = Eigen::Vector3d(std::cos(0.1), std::sin(0.1), 0.05);
  return c;
}

PlanCase OscillatorNnCase() {
  Rng rng(8);
  const int n = 2000;
  Eigen::MatrixXd x(n, 2), u(n, 1), xdot(n, 2);
  for (int i = 0; i < n; ++i) {
    x(i, 0) = rng.Uniform(-1.5, 1.5);
    x(i, 1) = rng.Uniform(-1.5, 1.5);
    u(i, 0) = rng.Uniform(-4.0, 4.0);
    xdot(i, 0) = x(i, 1);
    xdot(i, 1) = -2.0 * x(i, 0) - 0.3 * x(i, 1) + u(i, 0);
  }
  NnOptions options;
  options.first_steps = 300;
  NnTrainer trainer(2, 1, options);
  std::shared_ptr<const NnModel> model = trainer.Fit(x, u, xdot);
  PlanCase c = OscillatorCase();  // its problem and x0
  c.name = "oscillator-nn";
  c.flops_per_eval = NnFlops(*model);
  c.model = std::move(model);
  return c;
}

std::vector<Transition> PendulumTransitions(int n, double sigma, uint64_t seed) {
  Rng rng(seed);
  std::vector<Transition> out;
  out.reserve(static_cast<size_t>(n));
  Eigen::Vector2d s;
  const auto observe = [&](const Eigen::Vector2d& q) {
    Eigen::VectorXd x(3);
    x << std::cos(q(0)), std::sin(q(0)), q(1);
    if (sigma > 0) {
      for (int j = 0; j < 3; ++j) x(j) += rng.Normal(0.0, sigma);
    }
    return x;
  };
  Eigen::VectorXd obs;
  for (int i = 0; i < n; ++i) {
    if (i % 400 == 0) {
      s = Eigen::Vector2d(rng.Uniform(-M_PI, M_PI), rng.Uniform(-1.0, 1.0));
      obs = observe(s);
    }
    Transition tr;
    tr.x = obs;
    tr.u = Eigen::VectorXd::Constant(1, rng.Uniform(-4.0, 4.0));
    s = Rk4(s, tr.u(0), kDt, 4);
    obs = observe(s);
    tr.x_next = obs;
    tr.t = (i % 400) * kDt;
    out.push_back(std::move(tr));
  }
  return out;
}

FitCase MakeFitCase(int rows, int features) {
  FitCase c;
  c.name = std::to_string(rows) + "x" + std::to_string(features);
  c.options.threshold = 0.05;
  c.options.alpha = 1e-4;
  if (features == 8 || features == 15) {
    const std::vector<Transition> data = PendulumTransitions(rows, features == 15 ? 0.01 : 0.0, 3);
    Eigen::MatrixXd x(rows, 3), u(rows, 1), x_next(rows, 3);
    for (int i = 0; i < rows; ++i) {
      x.row(i) = data[static_cast<size_t>(i)].x.transpose();
      u.row(i) = data[static_cast<size_t>(i)].u.transpose();
      x_next.row(i) = data[static_cast<size_t>(i)].x_next.transpose();
    }
    LibraryOptions lib;
    if (features == 8) {
      lib.terms = {"1", "cos_th",         "sin_th",         "thdot",
                   "u", "cos_th * thdot", "sin_th * thdot", "thdot^2"};
    } else {
      lib.polynomial_degree = 2;
    }
    FeatureLibrary library(lib, {"cos_th", "sin_th", "thdot", "u"});
    library.Evaluate(x, u, &c.theta);
    c.y = (x_next - x) / kDt;
  } else if (features == 20) {
    Rng rng(11);
    Eigen::MatrixXd z(rows, 3);
    c.y.resize(rows, 2);
    for (int i = 0; i < rows; ++i) {
      const double p = rng.Uniform(-1.5, 1.5), v = rng.Uniform(-1.5, 1.5), u = rng.Uniform(-4, 4);
      z.row(i) << p, v, u;
      c.y(i, 0) = v + rng.Normal(0.0, 0.01);
      c.y(i, 1) = -2.0 * p - 0.3 * v + u + rng.Normal(0.0, 0.01);
    }
    LibraryOptions lib;
    lib.polynomial_degree = 3;
    FeatureLibrary library(lib, {"p", "v", "u"});
    library.Evaluate(z, &c.theta);
  } else {
    throw std::invalid_argument("bench: fit cases have 8, 15 or 20 features");
  }
  if (c.theta.cols() != features) throw std::logic_error("bench: wrong feature count");
  return c;
}

void WriteMatrix(const std::string& path, const Eigen::MatrixXd& m) {
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = m;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(rm.data()),
            static_cast<std::streamsize>(rm.size() * sizeof(double)));
  std::ofstream shape(path + ".shape", std::ios::trunc);
  shape << m.rows() << " " << m.cols() << "\n";
  if (!out || !shape) throw std::runtime_error("bench: cannot write " + path);
}

}  // namespace sindyrl::bench
