// The sparse policy: a policy from given coefficients against its definition, and the
// distillation against known answers (a linear network is recovered exactly; a tanh network
// closely), the threshold sweep's max_terms, the options' checks, and seeded reproducibility.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "model/sparse_model.hpp"
#include "policy/policy.hpp"
#include "policy/sparse_policy.hpp"

namespace sindyrl {
namespace {

using Names = std::vector<std::string>;

int Column(const Names& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  REQUIRE(it != names.end());
  return static_cast<int>(it - names.begin());
}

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
    fit.coefficients(terms[i].first, Column(names, terms[i].second)) = values[i];
  }
  fit.support = (fit.coefficients.array() != 0.0).matrix();
  fit.nonzero = static_cast<int>(fit.support.count());
  fit.rmse = Eigen::VectorXd::Zero(fit.coefficients.rows());
  return std::make_shared<const SparseModel>(ModelKind::kSindy, std::move(library),
                                             static_cast<int>(states.size()),
                                             static_cast<int>(actions.size()), std::move(fit));
}

// ṗ = v, v̇ = −2p − v + 0.5u: a damped oscillator, so the rollouts stay near the starts.
std::shared_ptr<const SparseModel> DampedModel() {
  return MakeModel(1, {"p", "v"}, {"u"}, {{0, "v"}, {1, "p"}, {1, "v"}, {1, "u"}},
                   {1.0, -2.0, -1.0, 0.5});
}

ControlProblem Problem(double low, double high) {
  ControlProblem problem;
  problem.dt = 0.05;
  problem.u_low = Eigen::VectorXd::Constant(1, low);
  problem.u_high = Eigen::VectorXd::Constant(1, high);
  return problem;
}

// Pendulum-v1's dynamics in (cos θ, sin θ, θ̇), θ = 0 upright, u in [−2, 2].
std::shared_ptr<const SparseModel> PendulumModel() {
  return MakeModel(2, {"c", "s", "w"}, {"u"}, {{0, "s w"}, {1, "c w"}, {2, "s"}, {2, "u"}},
                   {-1.0, 1.0, 15.0, 3.0});
}

ControlProblem PendulumProblem() {
  ControlProblem problem = Problem(-2.0, 2.0);
  problem.angles = {AnglePair{0, 1}};
  return problem;
}

Eigen::MatrixXd UniformStarts(int n, int dim, double half, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd x(n, dim);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < dim; ++j) x(i, j) = rng.Uniform(-half, half);
  }
  return x;
}

Eigen::MatrixXd PendulumStarts(int n, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd x(n, 3);
  for (int i = 0; i < n; ++i) {
    const double th = rng.Uniform(-M_PI, M_PI);
    x.row(i) << std::cos(th), std::sin(th), rng.Uniform(-1.0, 1.0);
  }
  return x;
}

// A tanh network over the pendulum's states (small first layer: smooth over the states seen).
Policy TanhPolicy(uint64_t seed) {
  Rng rng(seed);
  PolicyOptions options;
  options.hidden = {16};
  options.output_scale = 1.0;
  Policy policy(3, Eigen::VectorXd::Constant(1, -2.0), Eigen::VectorXd::Constant(1, 2.0), options,
                &rng);
  policy.mutable_net()->mutable_layers()->front().w *= 0.5;
  return policy;
}

SparsePolicyFit FitPendulum(const Policy& policy, const SparsePolicyOptions& options,
                            uint64_t seed) {
  Rng rng(seed);
  return FitSparsePolicy(policy, *PendulumModel(), PendulumProblem(), Integrator::kEuler,
                         PendulumStarts(32, 3), 100, {"c", "s", "w"}, options, &rng);
}

}  // namespace

TEST_CASE("sparse policy: acts as its coefficients times the library, clipped", "[sparse_policy]") {
  LibraryOptions lib;
  lib.polynomial_degree = 2;
  FeatureLibrary library(lib, {"c", "s", "w"}, {AnglePair{0, 1}});
  const Names names = library.names();
  Eigen::MatrixXd xi = Eigen::MatrixXd::Zero(2, library.size());
  xi(0, Column(names, "1")) = 0.5;
  xi(0, Column(names, "s")) = -10.2;
  xi(0, Column(names, "w")) = 3.1;
  xi(1, Column(names, "c w")) = 2.0;
  const Eigen::Vector2d low(-2.0, -1.0), high(2.0, 1.0);
  const SparsePolicy policy(library, xi, low, high);

  CHECK_FALSE(policy.empty());
  CHECK(policy.action_dim() == 2);
  CHECK(policy.nonzero() == 4);
  CHECK(policy.feature_names() == names);
  CHECK(policy.Equations({"u0", "u1"}) ==
        Names{"u0 =  0.500 1 + -10.200 s +  3.100 w", "u1 =  2.000 c w"});

  // One state: u1 = 2·cos(0.3)·0.7 = 1.34 is clipped to 1, u0 = −0.34 is not.
  const Eigen::Vector3d x(std::cos(0.3), std::sin(0.3), 0.7);
  const Eigen::VectorXd u = policy.Act(x);
  const Eigen::VectorXd expected = (xi * library.EvaluatePoint(x)).cwiseMax(low).cwiseMin(high);
  REQUIRE(u.size() == 2);
  CHECK(u(0) == Approx(0.5 - 10.2 * std::sin(0.3) + 3.1 * 0.7).margin(1e-12));
  CHECK(u(1) == 1.0);
  CHECK((u - expected).cwiseAbs().maxCoeff() < 1e-12);

  // Batched: every row the single Act's bits, clipped or not.
  Eigen::MatrixXd states = PendulumStarts(50, 9);
  states.col(2) *= 3.0;
  Eigen::MatrixXd batch;
  policy.Act(states, &batch);
  REQUIRE(batch.rows() == 50);
  REQUIRE(batch.cols() == 2);
  Eigen::MatrixXd theta;
  library.Evaluate(states, &theta);
  for (Eigen::Index i = 0; i < states.rows(); ++i) {
    CAPTURE(i);
    const Eigen::VectorXd one = policy.Act(Eigen::VectorXd(states.row(i).transpose()));
    CHECK(batch.row(i) == one.transpose());
    const Eigen::VectorXd want = (xi * theta.row(i).transpose()).cwiseMax(low).cwiseMin(high);
    CHECK((one - want).cwiseAbs().maxCoeff() < 1e-12);
  }
}

TEST_CASE("sparse policy: no terms acts at zero (clipped) and prints 0", "[sparse_policy]") {
  LibraryOptions lib;
  lib.polynomial_degree = 1;
  FeatureLibrary library(lib, {"x"});
  const SparsePolicy zero(library, Eigen::MatrixXd::Zero(1, library.size()),
                          Eigen::VectorXd::Constant(1, 0.5), Eigen::VectorXd::Constant(1, 1.0));
  CHECK(zero.nonzero() == 0);
  CHECK(zero.Equations({"u"}) == Names{"u =  0.000"});
  CHECK(zero.Act(Eigen::VectorXd::Constant(1, 3.0))(0) == 0.5);
  CHECK(SparsePolicy().empty());
  CHECK_THROWS_AS(SparsePolicy(library, Eigen::MatrixXd::Zero(1, 5), Eigen::VectorXd::Zero(1),
                               Eigen::VectorXd::Zero(1)),
                  Error);
}

TEST_CASE("sparse policy: a linear network is recovered exactly", "[sparse_policy]") {
  // No hidden layer: μ = c + h·(x·W + b) with c = 1, h = 6, so u = 1 − p − 0.5·v (never near
  // the bounds [−5, 7] on these rollouts).
  Rng init(1);
  PolicyOptions options;
  options.hidden = {};
  Policy network(2, Eigen::VectorXd::Constant(1, -5.0), Eigen::VectorXd::Constant(1, 7.0), options,
                 &init);
  DenseLayer& layer = network.mutable_net()->mutable_layers()->front();
  layer.w << -1.0 / 6.0, -0.5 / 6.0;
  layer.b.setZero();

  Rng rng(2);
  SparsePolicyOptions sparse;  // degree 3, thresholds from 0
  const SparsePolicyFit fit =
      FitSparsePolicy(network, *DampedModel(), Problem(-5.0, 7.0), Integrator::kEuler,
                      UniformStarts(16, 2, 1.0, 3), 100, {"p", "v"}, sparse, &rng);
  const SparsePolicy& policy = fit.policy;
  const Names names = policy.feature_names();
  CHECK(names.size() == 10);
  CAPTURE(policy.coefficients(), fit.threshold);
  CHECK(fit.error < 1e-9);
  CHECK(policy.nonzero() == 3);
  CHECK(policy.coefficients()(0, Column(names, "1")) == Approx(1.0).margin(1e-9));
  CHECK(policy.coefficients()(0, Column(names, "p")) == Approx(-1.0).margin(1e-9));
  CHECK(policy.coefficients()(0, Column(names, "v")) == Approx(-0.5).margin(1e-9));
  CHECK(policy.Equations({"u"}) == Names{"u =  1.000 1 + -1.000 p + -0.500 v"});
  const Eigen::Vector2d x(0.3, -0.2);
  CHECK(policy.Act(x)(0) == Approx(network.Act(x)(0)).margin(1e-9));
}

TEST_CASE("sparse policy: non-finite states are left out", "[sparse_policy]") {
  Rng init(1);
  PolicyOptions options;
  options.hidden = {};
  Policy network(2, Eigen::VectorXd::Constant(1, -5.0), Eigen::VectorXd::Constant(1, 7.0), options,
                 &init);
  network.mutable_net()->mutable_layers()->front().w << -1.0 / 6.0, -0.5 / 6.0;
  network.mutable_net()->mutable_layers()->front().b.setZero();
  Eigen::MatrixXd starts = UniformStarts(16, 2, 1.0, 3);
  for (int i = 0; i < starts.rows(); i += 2) starts(i, 1) = NAN;
  Rng rng(2);
  const SparsePolicyFit fit =
      FitSparsePolicy(network, *DampedModel(), Problem(-5.0, 7.0), Integrator::kEuler, starts, 100,
                      {"p", "v"}, SparsePolicyOptions{}, &rng);
  CHECK(fit.error < 1e-9);
  CHECK(fit.policy.nonzero() == 3);

  starts.col(1).setConstant(NAN);
  try {
    FitSparsePolicy(network, *DampedModel(), Problem(-5.0, 7.0), Integrator::kEuler, starts, 100,
                    {"p", "v"}, SparsePolicyOptions{}, &rng);
    FAIL("no error for starts that are all non-finite");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kNoSolution);
  }
}

TEST_CASE("sparse policy: a smooth tanh network is matched closely", "[sparse_policy]") {
  const Policy network = TanhPolicy(5);
  const SparsePolicyFit fit = FitPendulum(network, SparsePolicyOptions{}, 11);
  const double h = 2.0;
  CAPTURE(fit.error, fit.threshold, fit.policy.Equations({"u"})[0]);
  CHECK(fit.error < 0.02 * h);
  CHECK(fit.policy.nonzero() <= 25);
  // The angle identities left s^2 (and its multiples) out of the basis.
  const Names names = fit.policy.feature_names();
  CHECK(std::find(names.begin(), names.end(), "s^2") == names.end());
  CHECK(std::find(names.begin(), names.end(), "c^2") != names.end());
  // Fewer terms cost accuracy.
  SparsePolicyOptions coarse;
  coarse.thresholds = {0.3};
  const SparsePolicyFit rough = FitPendulum(network, coarse, 11);
  CHECK(rough.policy.nonzero() < fit.policy.nonzero());
  CHECK(rough.error > fit.error);
}

TEST_CASE("sparse policy: the threshold sweep keeps within max_terms", "[sparse_policy]") {
  const Policy network = TanhPolicy(5);
  SparsePolicyOptions free;
  free.thresholds = {0.0, 0.01, 0.03, 0.1, 0.3};
  free.max_terms = 1000;
  const SparsePolicyFit loose = FitPendulum(network, free, 11);
  CHECK(loose.policy.nonzero() > 4);

  SparsePolicyOptions capped = free;
  capped.max_terms = 4;
  const SparsePolicyFit tight = FitPendulum(network, capped, 11);
  CAPTURE(tight.threshold, tight.error, tight.policy.Equations({"u"})[0]);
  CHECK(tight.policy.nonzero() <= 4);
  CHECK(tight.threshold > loose.threshold);
  CHECK(tight.error >= loose.error);
  // The capped fit is the best of the sweep's fits within 4 terms.
  for (const double t : free.thresholds) {
    SparsePolicyOptions one = free;
    one.thresholds = {t};
    const SparsePolicyFit single = FitPendulum(network, one, 11);
    CAPTURE(t, single.error, single.policy.nonzero());
    if (single.policy.nonzero() <= 4) CHECK(single.error >= tight.error);
  }

  // No threshold within max_terms: the fit with the fewest terms.
  SparsePolicyOptions none = free;
  none.thresholds = {0.0, 0.01};
  none.max_terms = 1;
  const SparsePolicyFit fewest = FitPendulum(network, none, 11);
  CHECK(fewest.threshold == 0.01);
  CHECK(fewest.policy.nonzero() > 1);
}

TEST_CASE("sparse policy: the options name what is wrong", "[sparse_policy]") {
  const auto field = [](const SparsePolicyOptions& o) {
    const Issue issue = o.Validate();
    return issue ? issue->field : std::string("(valid)");
  };
  SparsePolicyOptions o;
  CHECK(field(o) == "(valid)");
  o.library.polynomial_degree = 9;
  CHECK(field(o) == "library.polynomial_degree");
  o = {};
  o.thresholds = {0.1, 0.2, -1.0};
  CHECK(field(o) == "thresholds[2]");
  o.thresholds = {0.1, NAN};
  CHECK(field(o) == "thresholds[1]");
  o.thresholds = {INFINITY};
  CHECK(field(o) == "thresholds[0]");
  o.thresholds = {};
  CHECK(field(o) == "thresholds");
  o.thresholds.assign(33, 0.1);
  CHECK(field(o) == "thresholds");
  o.thresholds.assign(32, 0.1);
  CHECK(field(o) == "(valid)");
  o = {};
  o.max_terms = 0;
  CHECK(field(o) == "max_terms");
  o.max_terms = 1001;
  CHECK(field(o) == "max_terms");
  o = {};
  o.samples = 9;
  CHECK(field(o) == "samples");
  o.samples = 1000001;
  CHECK(field(o) == "samples");
  o = {};
  o.action_noise = -0.1;
  CHECK(field(o) == "action_noise");
  o.action_noise = NAN;
  CHECK(field(o) == "action_noise");

  // FitSparsePolicy refuses them with the field named, and a term that does not parse too.
  const Policy network = TanhPolicy(5);
  const auto thrown = [&](const SparsePolicyOptions& bad) {
    try {
      FitPendulum(network, bad, 1);
    } catch (const FieldError& e) {
      CHECK(e.code() == ErrorCode::kInvalidArgument);
      return e.issue().field;
    }
    return std::string("(nothing thrown)");
  };
  o = {};
  o.samples = 5;
  CHECK(thrown(o) == "samples");
  o = {};
  o.library.terms = {"sin(q)"};
  CHECK(thrown(o) == "library.terms[0]");
}

TEST_CASE("sparse policy: the same seed gives the same bits", "[sparse_policy]") {
  const Policy network = TanhPolicy(5);
  SparsePolicyOptions options;
  options.samples = 1000;
  const SparsePolicyFit a = FitPendulum(network, options, 21);
  const SparsePolicyFit b = FitPendulum(network, options, 21);
  const SparsePolicyFit c = FitPendulum(network, options, 22);
  const Eigen::MatrixXd& ca = a.policy.coefficients();
  const Eigen::MatrixXd& cb = b.policy.coefficients();
  REQUIRE(ca.rows() == cb.rows());
  REQUIRE(ca.cols() == cb.cols());
  CHECK(std::memcmp(ca.data(), cb.data(), sizeof(double) * static_cast<size_t>(ca.size())) == 0);
  CHECK(a.error == b.error);
  CHECK(a.threshold == b.threshold);
  CHECK(c.policy.coefficients() != ca);  // another seed, other rollouts
}

}  // namespace sindyrl
