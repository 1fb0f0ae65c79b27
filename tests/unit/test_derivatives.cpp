// Exact derivatives: the library's terms, every model kind (sindy, ls, nn, ensembles and their
// members; forward, midpoint and discrete fits), one planner step through Euler, RK4 or a map and
// the unit-circle projection, the stage cost's gradient and Gauss–Newton Hessian, and a
// trajectory's; each against central differences of the very functions the rollouts evaluate.
//
// The check: |exact − differenced| ≤ 1e-7·max(|differenced|, 0.01) per entry (relative, with an
// absolute floor of 1e-9 for entries below 0.01). Smooth functions (Θ·Ξᵀ, the steps of sparse
// models, the cost) are differenced by Richardson's extrapolation of central differences with
// h = 1e-3·max(1, |z|) (error O(h⁴) ≈ 1e-12, rounding ≈ 1e-13); a network is piecewise linear,
// so it gets plain central differences with h = 1e-5·max(1, |z|), small enough to cross no ReLU
// kink at these seeded points and exact there up to rounding (≈ 1e-10).

#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <string>

#include "control/linearize.hpp"
#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "model/nn_model.hpp"
#include "model/sparse_model.hpp"
#include "planner/planner.hpp"
#include "session/session.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;
using Fn = std::function<Eigen::VectorXd(const Eigen::VectorXd&)>;

constexpr double kRelative = 1e-7;
constexpr double kFloor = 0.01;
constexpr double kG = 9.81, kB = 0.1;  // the pendulum (docs/environments.md)

enum class Difference { kRichardson, kCentral };

// ∂fn/∂z by differences, one column per component of z.
Eigen::MatrixXd Differenced(const Fn& fn, const Eigen::VectorXd& z, Difference how) {
  const Eigen::VectorXd f0 = fn(z);
  Eigen::MatrixXd jac(f0.size(), z.size());
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    const auto central = [&](double h) {
      Eigen::VectorXd zp = z, zm = z;
      zp(i) += h;
      zm(i) -= h;
      return Eigen::VectorXd((fn(zp) - fn(zm)) / (zp(i) - zm(i)));
    };
    const double scale = std::max(1.0, std::abs(z(i)));
    if (how == Difference::kCentral) {
      jac.col(i) = central(1e-5 * scale);
    } else {
      const double h = 1e-3 * scale;
      jac.col(i) = (4.0 * central(0.5 * h) - central(h)) / 3.0;
    }
  }
  return jac;
}

// Largest |exact − differenced| / max(|differenced|, kFloor).
double Mismatch(const Eigen::MatrixXd& exact, const Eigen::MatrixXd& differenced) {
  REQUIRE(exact.rows() == differenced.rows());
  REQUIRE(exact.cols() == differenced.cols());
  if (exact.size() == 0) return 0.0;
  return ((exact - differenced).array().abs() / differenced.array().abs().max(kFloor)).maxCoeff();
}

Eigen::VectorXd Join(const Eigen::VectorXd& x, const Eigen::VectorXd& u) {
  Eigen::VectorXd z(x.size() + u.size());
  z << x, u;
  return z;
}

Eigen::VectorXd Value(const DynamicsModel& model, const Eigen::VectorXd& z, double t) {
  const int nx = model.state_dim();
  Eigen::MatrixXd out;
  ModelScratch scratch;
  model.Derivative(Eigen::MatrixXd(z.head(nx).transpose()),
                   Eigen::MatrixXd(z.tail(model.action_dim()).transpose()), t, &out, &scratch);
  return out.row(0).transpose();
}

// An NnModel evaluated in double (its network()), so that differences of it, and of rollouts of
// it, measure derivatives rather than the float32 copy's rounding; Jacobian is the NnModel's.
class DoubleNn final : public DynamicsModel {
 public:
  explicit DoubleNn(const NnModel& nn) : nn_(nn) {}
  std::string kind() const override { return "nn"; }
  int state_dim() const override { return nn_.state_dim(); }
  int action_dim() const override { return nn_.action_dim(); }
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double /*t*/,
                  Eigen::MatrixXd* xdot, ModelScratch* /*scratch*/) const override {
    Eigen::MatrixXd z(x.rows(), x.cols() + u.cols());
    z << x, u;
    MlpWorkspace ws;
    *xdot = nn_.network().Forward(z, &ws);
  }
  void Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t, Eigen::MatrixXd* a,
                Eigen::MatrixXd* b) const override {
    nn_.Jacobian(x, u, t, a, b);
  }

 private:
  const NnModel& nn_;
};

// The pendulum's state on the circle with noise, the true continuous dynamics.
Eigen::VectorXd PendulumRate(const Eigen::VectorXd& x, double u) {
  Eigen::VectorXd d(3);
  d << -x(1) * x(2), x(0) * x(2), -kB * x(2) - kG * x(1) + u;
  return d;
}

std::vector<Transition> PendulumData(int n, double dt, uint64_t seed) {
  Rng rng(seed);
  std::vector<Transition> out;
  for (int i = 0; i < n; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI), w = rng.Uniform(-3, 3);
    Transition tr;
    tr.x = Eigen::Vector3d(std::cos(th), std::sin(th), w);
    tr.u = Eigen::VectorXd::Constant(1, rng.Uniform(-4, 4));
    Eigen::VectorXd x = tr.x;
    for (int s = 0; s < 10; ++s) x += (dt / 10) * PendulumRate(x, tr.u(0));
    for (Eigen::Index j = 0; j < 3; ++j) x(j) += rng.Normal(0.0, 1e-3);
    tr.x_next = x;
    tr.t = dt * i;
    out.push_back(std::move(tr));
  }
  return out;
}

CostTerm Term(CostTerm::Kind kind, int index, double weight) {
  CostTerm t;
  t.kind = kind;
  t.index = index;
  t.weight = weight;
  return t;
}

// Every kind of cost term: angle, state target, sine reference, action.
Cost FullCost() {
  CostTerm angle = Term(CostTerm::Kind::kAngle, 0, 1.0);
  angle.sin_index = 1;
  angle.target = M_PI;
  CostTerm state = Term(CostTerm::Kind::kState, 2, 0.1);
  state.target = 0.5;
  CostTerm reference = Term(CostTerm::Kind::kStateReference, 0, 0.3);
  reference.reference = SineReference{0.5, 2.0, 0.25, 0.1};
  return Cost({angle, state, reference, Term(CostTerm::Kind::kAction, 0, 0.001)});
}

struct Case {
  const char* name;
  ModelKind kind;
  DerivativeTarget target;
  bool ensemble;
};

SessionConfig PendulumConfig(const Case& c, Integrator integrator) {
  SessionConfig config;
  config.name = c.name;
  config.state_names = {"cos_th", "sin_th", "thdot"};
  config.action_names = {"u"};
  config.dt = 0.05;
  config.u_low = Eigen::VectorXd::Constant(1, -4.0);
  config.u_high = Eigen::VectorXd::Constant(1, 4.0);
  config.angles = {AnglePair{0, 1}};
  config.model.kind = c.kind;
  config.model.derivative = c.target;
  config.model.library.polynomial_degree = 2;
  // Every factor kind and custom products, beside the monomials.
  config.model.library.terms = {"sin(thdot)", "cos_th*cos(u)", "thdot^3*sin(thdot)",
                                "sin(sin_th)*cos(cos_th)*u"};
  config.model.stlsq.threshold = 0.02;
  config.model.stlsq.alpha = 1e-5;
  if (c.ensemble) {
    EnsembleOptions e;
    e.n_models = 3;
    e.seed = 7;
    config.model.ensemble = e;
  }
  config.model.nn.hidden = {16, 16};
  config.model.nn.first_steps = 300;
  config.refit.every = 0;
  config.refit.window = 0;
  config.refit.min_samples = 1;
  config.planner.integrator = integrator;
  config.planner.horizon = 5;
  config.planner.population = 8;
  config.cost = FullCost();
  REQUIRE_FALSE(config.Validate());
  return config;
}

const Case kCases[] = {
    {"sindy forward", ModelKind::kSindy, DerivativeTarget::kForward, false},
    {"sindy midpoint", ModelKind::kSindy, DerivativeTarget::kMidpoint, false},
    {"sindy discrete", ModelKind::kSindy, DerivativeTarget::kDiscrete, false},
    {"ls forward", ModelKind::kLs, DerivativeTarget::kForward, false},
    {"ls midpoint", ModelKind::kLs, DerivativeTarget::kMidpoint, false},
    {"ls discrete", ModelKind::kLs, DerivativeTarget::kDiscrete, false},
    {"sindy ensemble forward", ModelKind::kSindy, DerivativeTarget::kForward, true},
    {"ls ensemble midpoint", ModelKind::kLs, DerivativeTarget::kMidpoint, true},
    {"sindy ensemble discrete", ModelKind::kSindy, DerivativeTarget::kDiscrete, true},
    {"nn forward", ModelKind::kNn, DerivativeTarget::kForward, false},
};

// Points near the data: on or near the circle, moderate rates and actions.
Eigen::VectorXd RandomState(Rng* rng) {
  const double th = rng->Uniform(-M_PI, M_PI), r = rng->Uniform(0.9, 1.1);
  return Eigen::Vector3d(r * std::cos(th), r * std::sin(th), rng->Uniform(-2.5, 2.5));
}

// The model's own Jacobian against differences of what it evaluates.
void CheckModelJacobian(const DynamicsModel& model, const DynamicsModel& evaluated,
                        const Eigen::VectorXd& x, const Eigen::VectorXd& u, Difference how) {
  Eigen::MatrixXd a, b;
  model.Jacobian(x, u, 0.3, &a, &b);
  REQUIRE(a.rows() == 3);
  REQUIRE(a.cols() == 3);
  REQUIRE(b.cols() == 1);
  const Eigen::MatrixXd fd = Differenced(
      [&](const Eigen::VectorXd& z) { return Value(evaluated, z, 0.3); }, Join(x, u), how);
  CAPTURE(test::Str(a), test::Str(fd.leftCols(3)));
  CHECK(Mismatch(a, fd.leftCols(3)) <= kRelative);
  CHECK(Mismatch(b, fd.rightCols(1)) <= kRelative);
}

// One step's (A_d, B_d) against differences of Rollout's first step: the planner's own code
// (the fused kernel for a sparse model).
void CheckStep(const DynamicsModel& model, const ControlProblem& problem, Integrator integrator,
               const Eigen::VectorXd& x, const Eigen::VectorXd& u, Difference how) {
  const double t = 0.7;
  const StepLinearization step = LinearizeStep(model, problem, integrator, x, u, t);
  const auto next = [&](const Eigen::VectorXd& z) {
    const Eigen::MatrixXd states =
        Rollout(model, problem, z.head(3), t, Eigen::MatrixXd(z.tail(1).transpose()), integrator);
    return Eigen::VectorXd(states.row(1).transpose());
  };
  const Eigen::MatrixXd fd = Differenced(next, Join(x, u), how);
  CAPTURE(test::Str(step.a), test::Str(fd.leftCols(3)));
  CHECK(Mismatch(step.a, fd.leftCols(3)) <= kRelative);
  CHECK(Mismatch(step.b, fd.rightCols(1)) <= kRelative);
  CHECK(test::MaxScaledDiff(step.x_next, next(Join(x, u))) <= 1e-12);
}

TEST_CASE("derivatives: every library term against differences", "[derivatives]") {
  LibraryOptions options;
  options.polynomial_degree = 3;
  options.terms = {"sin(a)", "cos(b)", "a^4*cos(a)", "sin(a)*cos(a)*b^2", "u^5", "sin(u)*a*b"};
  const FeatureLibrary library(options, {"a", "b", "u"});
  Rng rng(3);
  for (int p = 0; p < 5; ++p) {
    const Eigen::Vector3d z(rng.Uniform(-2, 2), rng.Uniform(-2, 2), rng.Uniform(-2, 2));
    const Eigen::MatrixXd exact = library.Jacobian(z);
    const Eigen::MatrixXd fd =
        Differenced([&](const Eigen::VectorXd& v) { return library.EvaluatePoint(v); }, z,
                    Difference::kRichardson);
    CAPTURE(p, test::Str(exact - fd));
    CHECK(Mismatch(exact, fd) <= kRelative);
  }
  // A zero factor: the product rule with the other factors, never a quotient.
  const Eigen::MatrixXd at_zero = library.Jacobian(Eigen::Vector3d(0.0, 2.0, 0.0));
  CHECK(at_zero.allFinite());
  const std::vector<std::string> names = library.names();
  const auto column = [&](const std::string& name) {
    return static_cast<Eigen::Index>(std::find(names.begin(), names.end(), name) - names.begin());
  };
  CHECK(at_zero(column("a b"), 0) == 2.0);         // ∂(a·b)/∂a = b
  CHECK(at_zero(column("sin(u) a b"), 2) == 0.0);  // cos(0)·a·b with a = 0
  CHECK(at_zero(column("sin(u) a b"), 0) == 0.0);  // sin(0)·b
}

TEST_CASE("derivatives: the pendulum's true model's A and B at a point", "[derivatives]") {
  // ẋ of (cos θ, sin θ, θ̇) = (−sin θ·θ̇, cos θ·θ̇, −b·θ̇ − g·sin θ + u), as Θ·Ξᵀ.
  LibraryOptions options;
  options.polynomial_degree = 2;
  FeatureLibrary library(options, {"c", "s", "w", "u"});
  const Names names = library.names();
  const auto column = [&](const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    REQUIRE(it != names.end());
    return static_cast<Eigen::Index>(it - names.begin());
  };
  FitResult fit;
  fit.coefficients = Eigen::MatrixXd::Zero(3, library.size());
  fit.coefficients(0, column("s w")) = -1.0;
  fit.coefficients(1, column("c w")) = 1.0;
  fit.coefficients(2, column("w")) = -kB;
  fit.coefficients(2, column("s")) = -kG;
  fit.coefficients(2, column("u")) = 1.0;
  fit.support = (fit.coefficients.array() != 0.0).matrix();
  fit.rmse = Eigen::VectorXd::Zero(3);
  const SparseModel model(ModelKind::kSindy, std::move(library), 3, 1, fit);
  const double th = 2.5, w = -1.25;
  Eigen::MatrixXd a, b;
  model.Jacobian(Eigen::Vector3d(std::cos(th), std::sin(th), w), Eigen::VectorXd::Constant(1, 0.5),
                 0.0, &a, &b);
  Eigen::Matrix3d expected;
  expected << 0.0, -w, -std::sin(th),  //
      w, 0.0, std::cos(th),            //
      0.0, -kG, -kB;
  CHECK((a - expected).cwiseAbs().maxCoeff() <= 1e-15);
  CHECK(b == Eigen::Vector3d(0.0, 0.0, 1.0));
}

TEST_CASE("derivatives: every model kind, time kind and integrator against differences",
          "[derivatives]") {
  const Case& c = kCases[GENERATE(range(0, static_cast<int>(std::size(kCases))))];
  const Integrator integrator = GENERATE(Integrator::kEuler, Integrator::kRk4);
  CAPTURE(c.name, IntegratorName(integrator));
  Session session("d", PendulumConfig(c, integrator), 0.0);
  const std::vector<Transition> data = PendulumData(300, 0.05, 11);
  session.AddTransitions(data, std::vector<bool>(data.size(), true));
  const SnapshotPtr snapshot = session.Refit();
  const ModelPtr model = snapshot->dynamics();
  REQUIRE(model->time() == (c.target == DerivativeTarget::kDiscrete ? ModelTime::kDiscrete
                                                                    : ModelTime::kContinuous));
  REQUIRE(model->ensemble_size() == (c.ensemble ? 3 : 0));
  if (const SparseModel* sparse = snapshot->sparse()) {
    // The explicit terms take part: some coefficient of each is nonzero in an ls fit.
    if (c.kind == ModelKind::kLs) {
      CHECK((sparse->coefficients().rightCols(4).array() != 0.0).colwise().any().all());
    }
  }
  const ControlProblem problem = session.config().Problem();
  Rng rng(17);
  for (int p = 0; p < 3; ++p) {
    const Eigen::VectorXd x = RandomState(&rng);
    const Eigen::VectorXd u = Eigen::VectorXd::Constant(1, rng.Uniform(-4, 4));
    CAPTURE(p, test::Str(x.transpose()), u(0));
    if (const NnModel* nn = snapshot->nn()) {
      const DoubleNn exact(*nn);
      CheckModelJacobian(*nn, exact, x, u, Difference::kCentral);
      CheckStep(exact, problem, integrator, x, u, Difference::kCentral);
      continue;
    }
    CheckModelJacobian(*model, *model, x, u, Difference::kRichardson);
    CheckStep(*model, problem, integrator, x, u, Difference::kRichardson);
    for (int m = 0; m < model->ensemble_size(); ++m) {
      CAPTURE(m);
      CheckModelJacobian(model->member(m), model->member(m), x, u, Difference::kRichardson);
      CheckStep(model->member(m), problem, integrator, x, u, Difference::kRichardson);
    }
  }
}

TEST_CASE("derivatives: the projection maps each pair's radial direction to 0", "[derivatives]") {
  const Case c{"sindy forward", ModelKind::kSindy, DerivativeTarget::kForward, false};
  Session session("p", PendulumConfig(c, Integrator::kEuler), 0.0);
  const std::vector<Transition> data = PendulumData(300, 0.05, 5);
  session.AddTransitions(data, std::vector<bool>(data.size(), true));
  const ModelPtr model = session.Refit()->dynamics();
  ControlProblem problem = session.config().Problem();
  const Eigen::VectorXd x = Eigen::Vector3d(-0.8, 0.7, 0.4), u = Eigen::VectorXd::Constant(1, 1.0);
  const StepLinearization with = LinearizeStep(*model, problem, Integrator::kEuler, x, u, 0.0);
  // pᵀ·A_d = 0 and pᵀ·B_d = 0 on the pair's rows, p the projected point.
  const Eigen::RowVector2d p(with.x_next(0), with.x_next(1));
  CHECK((p * with.a.topRows(2)).cwiseAbs().maxCoeff() <= 1e-12);
  CHECK((p * with.b.topRows(2)).cwiseAbs().maxCoeff() <= 1e-12);
  problem.angles.clear();
  const StepLinearization without = LinearizeStep(*model, problem, Integrator::kEuler, x, u, 0.0);
  CHECK((p * without.a.topRows(2)).cwiseAbs().maxCoeff() > 0.1);
}

TEST_CASE("derivatives: the stage cost's gradient and Gauss-Newton Hessian", "[derivatives]") {
  const Cost cost = FullCost();
  Rng rng(23);
  for (int p = 0; p < 5; ++p) {
    const Eigen::VectorXd x = RandomState(&rng),
                          u = Eigen::VectorXd::Constant(1, rng.Uniform(-4, 4));
    const double t = rng.Uniform(0, 3);
    CAPTURE(p, test::Str(x.transpose()), u(0), t);
    CostDerivatives d;
    cost.Derivatives(x, u, t, &d);
    CHECK(d.value == cost.Evaluate(x, u, t));
    const Eigen::MatrixXd grad = Differenced(
        [&](const Eigen::VectorXd& z) {
          return Eigen::VectorXd::Constant(1, cost.Evaluate(z.head(3), z.tail(1), t));
        },
        Join(x, u), Difference::kRichardson);
    CHECK(Mismatch(d.lx.transpose(), grad.leftCols(3)) <= kRelative);
    CHECK(Mismatch(d.lu.transpose(), grad.rightCols(1)) <= kRelative);
    // Gauss–Newton: Σ 2w·∇r·∇rᵀ with each term's residual r differenced.
    Eigen::MatrixXd gn = Eigen::MatrixXd::Zero(4, 4);
    for (const CostTerm& term : cost.terms()) {
      const Eigen::MatrixXd g = Differenced(
          [&](const Eigen::VectorXd& z) {
            double r = 0.0;
            switch (term.kind) {
              case CostTerm::Kind::kState:
                r = z(term.index) - term.target;
                break;
              case CostTerm::Kind::kStateReference:
                r = z(term.index) - term.reference(t);
                break;
              case CostTerm::Kind::kAngle:
                r = WrapAngle(std::atan2(z(term.sin_index), z(term.index)) - term.target);
                break;
              case CostTerm::Kind::kAction:
                r = z(3 + term.index);
                break;
            }
            return Eigen::VectorXd::Constant(1, r);
          },
          Join(x, u), Difference::kRichardson);
      gn += 2.0 * term.weight * g.transpose() * g;
    }
    CHECK(Mismatch(d.lxx, gn.topLeftCorner(3, 3)) <= kRelative);
    CHECK(Mismatch(d.luu, gn.bottomRightCorner(1, 1)) <= kRelative);
    CHECK(d.lux.isZero(0.0));
  }
  // On target the Gauss–Newton Hessian is the Hessian: the left-out term has the residual 0.
  CostTerm angle = Term(CostTerm::Kind::kAngle, 0, 2.0);
  angle.sin_index = 1;
  angle.target = 0.4;
  const Cost on_target({angle});
  const Eigen::VectorXd x = Eigen::Vector3d(1.3 * std::cos(0.4), 1.3 * std::sin(0.4), 0.0);
  CostDerivatives d;
  on_target.Derivatives(x, Eigen::VectorXd::Zero(1), 0.0, &d);
  const Eigen::MatrixXd hessian = Differenced(
      [&](const Eigen::VectorXd& z) {
        CostDerivatives dz;
        on_target.Derivatives(z, Eigen::VectorXd::Zero(1), 0.0, &dz);
        return dz.lx;
      },
      x, Difference::kRichardson);
  CHECK(Mismatch(d.lxx, hessian) <= kRelative);
}

TEST_CASE("derivatives: a trajectory's steps and stage costs", "[derivatives]") {
  const Case c{"ls forward", ModelKind::kLs, DerivativeTarget::kForward, false};
  Session session("t", PendulumConfig(c, Integrator::kRk4), 0.0);
  const std::vector<Transition> data = PendulumData(300, 0.05, 9);
  session.AddTransitions(data, std::vector<bool>(data.size(), true));
  const ModelPtr model = session.Refit()->dynamics();
  const ControlProblem problem = session.config().Problem();
  Eigen::MatrixXd actions(6, 1);
  actions << 1.0, -2.0, 0.5, 3.0, -1.0, 0.0;
  const double t0 = 1.5;
  const Eigen::MatrixXd states =
      Rollout(*model, problem, Eigen::Vector3d(0.6, 0.8, -0.3), t0, actions, Integrator::kRk4);
  const TrajectoryLinearization lin =
      LinearizeTrajectory(*model, problem, Integrator::kRk4, states, actions, t0);
  REQUIRE(lin.a.size() == 6);
  REQUIRE(lin.b.size() == 6);
  REQUIRE(lin.cost.size() == 6);
  for (int k = 0; k < 6; ++k) {
    const Eigen::VectorXd x = states.row(k).transpose(), u = actions.row(k).transpose();
    const double t = t0 + k * problem.dt;
    const StepLinearization step = LinearizeStep(*model, problem, Integrator::kRk4, x, u, t);
    CHECK(lin.a[k] == step.a);
    CHECK(lin.b[k] == step.b);
    CHECK(test::MaxScaledDiff(step.x_next, states.row(k + 1).transpose()) <= 1e-12);
    CostDerivatives d;
    problem.cost.Derivatives(x, u, t, &d);
    CHECK(lin.cost[k].lx == d.lx);
    CHECK(lin.cost[k].lxx == d.lxx);
    CHECK(lin.cost[k].value == d.value);
  }
}

}  // namespace
}  // namespace sindyrl
