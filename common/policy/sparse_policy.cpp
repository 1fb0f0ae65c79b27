#include "policy/sparse_policy.hpp"

#include <algorithm>
#include <cmath>

#include "optimizer/stlsq.hpp"

namespace sindyrl {
namespace {

// θ_f at one state, x(v) its variable v: the factors multiplied in the library's order (powers
// by repeated products), so the single and the batched Act give the same bits.
template <typename X>
double TermValue(const Term& term, const X& x) {
  double value = 1.0;
  for (const Factor& f : term.factors) {
    const double a = x(f.var);
    switch (f.kind) {
      case Factor::Kind::kPower:
        for (int k = 0; k < f.power; ++k) value *= a;
        break;
      case Factor::Kind::kSin:
        value *= std::sin(a);
        break;
      case Factor::Kind::kCos:
        value *= std::cos(a);
        break;
    }
  }
  return value;
}

Eigen::RowVectorXd DrawRow(const Eigen::MatrixXd& rows, Rng* rng) {
  const auto n = static_cast<double>(rows.rows());
  const auto r = std::min(static_cast<Eigen::Index>(rng->Uniform() * n), rows.rows() - 1);
  return rows.row(r);
}

// The largest count of nonzero coefficients of one action.
int64_t MaxTermsPerAction(const Eigen::MatrixXd& coefficients) {
  int64_t most = 0;
  for (Eigen::Index j = 0; j < coefficients.rows(); ++j) {
    most = std::max<int64_t>(most, (coefficients.row(j).array() != 0.0).count());
  }
  return most;
}

// Up to `samples` finite states from rollouts of the policy's mean action plus noise: rounds of
// `rows` parallel rollouts of `length` steps, each row from a start drawn with rng. A row whose
// state turns non-finite is dropped for the rest of its round.
Eigen::MatrixXd CollectStates(const Policy& policy, const DynamicsModel& model,
                              const ControlProblem& problem, Integrator integrator,
                              const Eigen::MatrixXd& starts, int length, int samples,
                              double action_noise, Rng* rng) {
  const int nx = policy.state_dim(), nu = policy.action_dim();
  // Enough rows that one round usually covers the samples, so the states span whole
  // trajectories rather than many copies of their beginnings.
  const int rows = std::clamp((samples + length - 1) / length, 1, 256);
  const Eigen::RowVectorXd sigma = action_noise * policy.half_range();
  Eigen::MatrixXd out(samples, nx), x(rows, nx), u, next;
  PolicyWorkspace ws;
  StepScratch scratch;
  std::vector<char> alive(static_cast<size_t>(rows));
  int collected = 0;
  while (collected < samples) {
    const int before = collected;
    for (int r = 0; r < rows; ++r) x.row(r) = DrawRow(starts, rng);
    std::fill(alive.begin(), alive.end(), 1);
    for (int k = 0; k < length && collected < samples; ++k) {
      for (int r = 0; r < rows && collected < samples; ++r) {
        char& live = alive[static_cast<size_t>(r)];
        live = live && x.row(r).allFinite();
        if (live) out.row(collected++) = x.row(r);
      }
      if (collected >= samples || k + 1 == length) break;
      policy.Act(x, &u, &ws);
      for (int r = 0; r < rows; ++r) {
        for (int j = 0; j < nu; ++j) u(r, j) += sigma(j) * rng->Normal();
      }
      ClipActions(policy.u_low(), policy.u_high(), &u);
      StepBatch(model, problem, integrator, x, u, k * problem.dt, &next, &scratch);
      x.swap(next);
    }
    if (collected == before) break;  // every start is non-finite: no round will add a state
  }
  return out.topRows(collected);
}

}  // namespace

Issue SparsePolicyOptions::Validate() const {
  if (Issue issue = library.Validate()) return issue->Under("library");
  if (thresholds.empty() || thresholds.size() > 32) {
    return FieldIssue{"thresholds", "must have 1 to 32 entries"};
  }
  for (size_t i = 0; i < thresholds.size(); ++i) {
    if (!(std::isfinite(thresholds[i]) && thresholds[i] >= 0)) {
      return FieldIssue{"thresholds[" + std::to_string(i) + "]", "must be a finite number >= 0"};
    }
  }
  if (max_terms < 1 || max_terms > 1000) return FieldIssue{"max_terms", IntegerRange(1, 1000)};
  if (samples < 10 || samples > 1000000) return FieldIssue{"samples", IntegerRange(10, 1000000)};
  if (!(std::isfinite(action_noise) && action_noise >= 0)) {
    return FieldIssue{"action_noise", "must be a finite number >= 0"};
  }
  return std::nullopt;
}

SparsePolicy::SparsePolicy(FeatureLibrary library, Eigen::MatrixXd coefficients,
                           Eigen::VectorXd u_low, Eigen::VectorXd u_high)
    : library_(std::move(library)),
      coefficients_(std::move(coefficients)),
      u_low_(std::move(u_low)),
      u_high_(std::move(u_high)) {
  if (coefficients_.cols() != library_.size() || u_low_.size() != coefficients_.rows() ||
      u_high_.size() != coefficients_.rows()) {
    throw Error(ErrorCode::kInternal, "a sparse policy's coefficients must match its library");
  }
  for (int f = 0; f < library_.size(); ++f) {
    if ((coefficients_.col(f).array() != 0.0).any()) active_.push_back(f);
  }
}

std::vector<std::string> SparsePolicy::feature_names() const { return library_.names(); }

std::vector<std::string> SparsePolicy::Equations(
    const std::vector<std::string>& action_names) const {
  if (static_cast<int>(action_names.size()) != action_dim()) {
    throw Error(ErrorCode::kInternal, "Equations: one name per action");
  }
  // The right-hand sides as the models' equations print them (PySINDy's format).
  const std::vector<std::string> names = library_.names();
  std::vector<std::string> out;
  for (int j = 0; j < action_dim(); ++j) {
    out.push_back(action_names[static_cast<size_t>(j)] + " = " +
                  FormatEquation(coefficients_.row(j), names));
  }
  return out;
}

int64_t SparsePolicy::nonzero() const { return (coefficients_.array() != 0.0).count(); }

Eigen::VectorXd SparsePolicy::Act(const Eigen::VectorXd& x) const {
  if (x.size() != library_.num_variables()) {
    throw Error(ErrorCode::kInternal, "SparsePolicy::Act: wrong state size");
  }
  const double* p = x.data();
  const auto at = [p](int v) { return p[v]; };
  Eigen::VectorXd u = Eigen::VectorXd::Zero(action_dim());
  const std::vector<Term>& terms = library_.terms();
  for (const int f : active_) {
    const double theta = TermValue(terms[static_cast<size_t>(f)], at);
    for (int j = 0; j < u.size(); ++j) u(j) += coefficients_(j, f) * theta;
  }
  for (int j = 0; j < u.size(); ++j) u(j) = std::min(std::max(u(j), u_low_(j)), u_high_(j));
  return u;
}

void SparsePolicy::Act(const Eigen::MatrixXd& x, Eigen::MatrixXd* u) const {
  if (x.cols() != library_.num_variables()) {
    throw Error(ErrorCode::kInternal, "SparsePolicy::Act: wrong state size");
  }
  const Eigen::Index n = x.rows();
  const int nu = action_dim();
  u->setZero(n, nu);
  const std::vector<Term>& terms = library_.terms();
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto at = [&x, i](int v) { return x(i, v); };
    // The same sums in the same order as the single Act.
    for (const int f : active_) {
      const double theta = TermValue(terms[static_cast<size_t>(f)], at);
      for (int j = 0; j < nu; ++j) (*u)(i, j) += coefficients_(j, f) * theta;
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int j = 0; j < nu; ++j) (*u)(i, j) = std::min(std::max((*u)(i, j), u_low_(j)), u_high_(j));
  }
}

namespace {

// One threshold's fit: coefficients in action units, its held-out RMS error, its terms.
struct SparseCandidate {
  Eigen::MatrixXd coefficients;
  double threshold = 0, error = 0;
  int64_t terms = 0;
};

SparseCandidate ChooseCandidate(const std::vector<SparseCandidate>& candidates, int64_t max_terms,
                                double half_max) {
  // The smallest error among the fits within max_terms; errors equal to rounding (an exact
  // fit's noise terms, at threshold 0) go to the fewer terms. None within: the fewest terms.
  const auto fewer = [](const SparseCandidate& a, const SparseCandidate& b) {
    const bool lower = a.error < b.error || (std::isfinite(a.error) && !std::isfinite(b.error));
    return a.terms < b.terms || (a.terms == b.terms && lower);
  };
  const SparseCandidate* best = nullptr;
  for (const SparseCandidate& c : candidates) {
    if (c.terms > max_terms || !std::isfinite(c.error)) continue;
    if (!best || c.error < best->error) best = &c;
  }
  if (best) {
    const double tie = best->error * (1 + 1e-6) + 1e-12 * half_max;
    for (const SparseCandidate& c : candidates) {
      if (c.terms <= max_terms && c.error <= tie && fewer(c, *best)) best = &c;
    }
  } else {
    for (const SparseCandidate& c : candidates) {
      if (!best || fewer(c, *best)) best = &c;
    }
  }
  return *best;
}

}  // namespace

SparsePolicyFit FitSparsePolicy(const Policy& policy, const DynamicsModel& model,
                                const ControlProblem& problem, Integrator integrator,
                                const Eigen::MatrixXd& starts, int rollout_length,
                                const std::vector<std::string>& state_names,
                                const SparsePolicyOptions& options, Rng* rng) {
  if (Issue issue = options.Validate()) throw FieldError(*issue);
  const int nx = policy.state_dim(), nu = policy.action_dim();
  if (starts.rows() < 1 || starts.cols() != nx || rollout_length < 1 ||
      static_cast<int>(state_names.size()) != nx) {
    throw Error(ErrorCode::kInternal, "FitSparsePolicy: starts and names must fit the policy");
  }
  FeatureLibrary library = [&] {
    try {
      return FeatureLibrary(options.library, state_names, problem.angles);
    } catch (const FieldError& e) {
      throw FieldError(e.issue().Under("library"));
    }
  }();

  // States and the network's labels (the clipped mean, no noise); a row whose label is not
  // finite is left out with the non-finite states.
  const Eigen::MatrixXd visited =
      CollectStates(policy, model, problem, integrator, starts, rollout_length, options.samples,
                    options.action_noise, rng);
  Eigen::MatrixXd labels;
  PolicyWorkspace ws;
  policy.Act(visited, &labels, &ws);
  std::vector<Eigen::Index> kept;
  for (Eigen::Index i = 0; i < visited.rows(); ++i) {
    if (labels.row(i).allFinite()) kept.push_back(i);
  }
  if (kept.size() < 10) {
    throw Error(ErrorCode::kNoSolution,
                "the sparse policy: fewer than 10 finite states from the policy's rollouts");
  }

  // Every fifth sample is held out: deterministic, and spread over the rollouts' whole length.
  std::vector<Eigen::Index> train, held;
  for (size_t i = 0; i < kept.size(); ++i) (i % 5 == 4 ? held : train).push_back(kept[i]);
  const Eigen::MatrixXd x_train = visited(train, Eigen::all), x_held = visited(held, Eigen::all);
  const Eigen::MatrixXd u_held = labels(held, Eigen::all);

  // The targets in units of the bounds, (u − c)/h, so a threshold means the same for every
  // action; without a constant feature to take c back, u/h.
  int bias = -1;
  for (int f = 0; f < library.size() && bias < 0; ++f) {
    if (library.terms()[static_cast<size_t>(f)].factors.empty()) bias = f;
  }
  const Eigen::RowVectorXd centre =
      bias >= 0 ? policy.centre() : Eigen::RowVectorXd::Zero(nu).eval();
  const Eigen::RowVectorXd& half = policy.half_range();
  const Eigen::MatrixXd y =
      (labels(train, Eigen::all).rowwise() - centre).array().rowwise() / half.array();
  Eigen::MatrixXd theta;
  library.Evaluate(x_train, &theta);

  std::vector<SparseCandidate> candidates;
  Eigen::MatrixXd u_sparse;
  for (const double threshold : options.thresholds) {
    StlsqOptions stlsq;
    stlsq.threshold = threshold;
    Eigen::MatrixXd xi(nu, library.size());
    for (int j = 0; j < nu; ++j) xi.row(j) = FitStlsq(theta, y.col(j), stlsq).coefficients;
    xi = half.transpose().asDiagonal() * xi;  // back to action units
    if (bias >= 0) xi.col(bias) += centre.transpose();
    SparsePolicy candidate(library, xi, policy.u_low(), policy.u_high());
    candidate.Act(x_held, &u_sparse);
    const double error = std::sqrt((u_sparse - u_held).array().square().mean());
    const int64_t terms = MaxTermsPerAction(xi);
    candidates.push_back({std::move(xi), threshold, error, terms});
  }
  SparseCandidate chosen = ChooseCandidate(candidates, options.max_terms, half.maxCoeff());
  SparsePolicyFit fit;
  fit.policy = SparsePolicy(std::move(library), std::move(chosen.coefficients), policy.u_low(),
                            policy.u_high());
  fit.threshold = chosen.threshold;
  fit.error = chosen.error;
  return fit;
}

}  // namespace sindyrl
