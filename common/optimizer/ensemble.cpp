#include "optimizer/ensemble.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

namespace sindyrl {
namespace {

// An index in [0, n) from 53 random bits (the bias against n is below 2^-40 for any n here).
int64_t Index(Rng* rng, int64_t n) {
  return std::min<int64_t>(n - 1, static_cast<int64_t>(rng->Uniform() * static_cast<double>(n)));
}

// k distinct indices of [0, n), in draw order (a partial Fisher–Yates shuffle).
std::vector<int64_t> Distinct(Rng* rng, int64_t n, int64_t k) {
  std::vector<int64_t> pool(static_cast<size_t>(n));
  std::iota(pool.begin(), pool.end(), 0);
  for (int64_t i = 0; i < k; ++i) {
    const int64_t j = i + Index(rng, n - i);
    std::swap(pool[static_cast<size_t>(i)], pool[static_cast<size_t>(j)]);
  }
  pool.resize(static_cast<size_t>(k));
  return pool;
}

void CheckGiven(const EnsembleDraws& g, const EnsembleOptions& o, int64_t n, int p) {
  const auto count = [&](size_t size, const char* what) {
    if (size != 0 && size != static_cast<size_t>(o.n_models)) {
      ThrowInvalid(std::string("ensemble.") + what + " lists " + std::to_string(size) +
                   " members; the session's model.ensemble.n_models is " +
                   std::to_string(o.n_models));
    }
  };
  count(g.rows.size(), "rows");
  count(g.features.size(), "features");
  for (size_t m = 0; m < g.rows.size(); ++m) {
    const std::string f = "ensemble.rows[" + std::to_string(m) + "]";
    if (g.rows[m].empty()) ThrowInvalid(f + " must list at least one row");
    for (int64_t r : g.rows[m]) {
      if (r < 0 || r >= n) {
        ThrowInvalid(f + " holds row " + std::to_string(r) + "; the fit window has rows 0 to " +
                     std::to_string(n - 1));
      }
    }
  }
  for (size_t m = 0; m < g.features.size(); ++m) {
    const std::string f = "ensemble.features[" + std::to_string(m) + "]";
    if (g.features[m].empty()) ThrowInvalid(f + " must keep at least one feature");
    std::vector<int> sorted = g.features[m];
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
      ThrowInvalid(f + " lists a feature twice");
    }
    if (sorted.front() < 0 || sorted.back() >= p) {
      ThrowInvalid(f + " holds a feature outside 0 to " + std::to_string(p - 1));
    }
  }
}

// The k-th smallest of v (v is reordered).
double Nth(std::vector<double>* v, size_t k) {
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(k), v->end());
  return (*v)[k];
}

}  // namespace

const char* EnsembleAggregateName(EnsembleAggregate a) {
  return a == EnsembleAggregate::kMean ? "mean" : "median";
}

std::optional<EnsembleAggregate> ParseEnsembleAggregate(std::string_view name) {
  if (name == "median") return EnsembleAggregate::kMedian;
  if (name == "mean") return EnsembleAggregate::kMean;
  return std::nullopt;
}

Issue EnsembleOptions::Validate() const {
  if (n_models < 1 || n_models > 1000) return FieldIssue{"n_models", IntegerRange(1, 1000)};
  if (!bagging && !library_ensemble) {
    return FieldIssue{"bagging", "or library_ensemble must be true (else use no ensemble)"};
  }
  if (n_subset && *n_subset < 1) return FieldIssue{"n_subset", IntegerAtLeast(1)};
  if (library_ensemble && (n_candidates_to_drop < 1 || n_candidates_to_drop > 1000)) {
    return FieldIssue{"n_candidates_to_drop", IntegerRange(1, 1000)};
  }
  return std::nullopt;
}

void SummarizeMembers(const std::vector<Eigen::MatrixXd>& members, EnsembleAggregate aggregate,
                      Eigen::MatrixXd* center, Eigen::MatrixXd* stddev,
                      Eigen::MatrixXd* inclusion) {
  const Eigen::Index rows = members.at(0).rows(), cols = members[0].cols();
  const size_t m = members.size();
  center->resize(rows, cols);
  stddev->resize(rows, cols);
  inclusion->resize(rows, cols);
  std::vector<double> v(m);
  for (Eigen::Index i = 0; i < rows; ++i) {
    for (Eigen::Index j = 0; j < cols; ++j) {
      double sum = 0.0;
      int nonzero = 0;
      for (size_t k = 0; k < m; ++k) {
        v[k] = members[k](i, j);
        sum += v[k];
        nonzero += v[k] != 0.0;
      }
      const double mean = sum / static_cast<double>(m);
      double ss = 0.0;
      for (double x : v) ss += (x - mean) * (x - mean);
      (*stddev)(i, j) = std::sqrt(ss / static_cast<double>(m));
      (*inclusion)(i, j) = static_cast<double>(nonzero) / static_cast<double>(m);
      if (aggregate == EnsembleAggregate::kMean) {
        (*center)(i, j) = mean;
      } else if (m % 2 == 1) {
        (*center)(i, j) = Nth(&v, m / 2);
      } else {  // NumPy's median of an even count: the mean of the two middle values
        const double hi = Nth(&v, m / 2);
        const double lo =
            *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m / 2));
        (*center)(i, j) = 0.5 * (lo + hi);
      }
    }
  }
}

std::vector<int64_t> DrawMemberRows(const EnsembleOptions& o, int64_t n, Rng* rng) {
  std::vector<int64_t> rows;
  if (!o.bagging) {
    rows.resize(static_cast<size_t>(n));
    std::iota(rows.begin(), rows.end(), 0);
    return rows;
  }
  int64_t subset = o.n_subset.value_or(o.replace ? n : static_cast<int64_t>(0.6 * n));
  if (!o.replace) subset = std::min(subset, n);
  subset = std::max<int64_t>(subset, 1);
  if (!o.replace) return Distinct(rng, n, subset);
  rows.resize(static_cast<size_t>(subset));
  for (int64_t& r : rows) r = Index(rng, n);
  return rows;
}

void CheckGivenRows(const EnsembleDraws& given, const EnsembleOptions& options, int64_t n) {
  CheckGiven(given, options, n, 1);
}

EnsembleFit FitEnsemble(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y,
                        const EnsembleOptions& o, const MemberFit& base, Rng* rng,
                        const EnsembleDraws* given) {
  const auto start = std::chrono::steady_clock::now();
  const int64_t n = theta.rows();
  const int p = static_cast<int>(theta.cols());
  if (given) CheckGiven(*given, o, n, p);
  const int drop = o.library_ensemble && o.n_candidates_to_drop < p ? o.n_candidates_to_drop : 0;

  EnsembleFit out;
  out.draws.rows.resize(static_cast<size_t>(o.n_models));
  out.draws.features.resize(static_cast<size_t>(o.n_models));
  int iterations = 0;
  for (int m = 0; m < o.n_models; ++m) {
    const auto mi = static_cast<size_t>(m);
    std::vector<int64_t>& rows = out.draws.rows[mi];
    rows = given && !given->rows.empty() ? given->rows[mi] : DrawMemberRows(o, n, rng);
    std::vector<int>& kept = out.draws.features[mi];
    if (given && !given->features.empty()) {
      kept = given->features[mi];
    } else if (drop > 0) {
      for (int64_t j : Distinct(rng, p, p - drop)) kept.push_back(static_cast<int>(j));
    } else {
      kept.resize(static_cast<size_t>(p));
      std::iota(kept.begin(), kept.end(), 0);
    }
    std::sort(kept.begin(), kept.end());

    Eigen::MatrixXd t(static_cast<Eigen::Index>(rows.size()),
                      static_cast<Eigen::Index>(kept.size()));
    Eigen::MatrixXd yy(static_cast<Eigen::Index>(rows.size()), y.cols());
    for (size_t r = 0; r < rows.size(); ++r) {
      const auto ri = static_cast<Eigen::Index>(r);
      yy.row(ri) = y.row(rows[r]);
      for (size_t j = 0; j < kept.size(); ++j) {
        t(ri, static_cast<Eigen::Index>(j)) = theta(rows[r], kept[j]);
      }
    }
    const FitResult f = base(t, yy);
    iterations = std::max(iterations, f.iterations);
    Eigen::MatrixXd full = Eigen::MatrixXd::Zero(y.cols(), p);
    for (size_t j = 0; j < kept.size(); ++j)
      full.col(kept[j]) = f.coefficients.col(static_cast<Eigen::Index>(j));
    out.members.push_back(std::move(full));
  }

  FitResult& a = out.aggregate;
  SummarizeMembers(out.members, o.aggregate, &a.coefficients, &out.coefficients_std,
                   &out.inclusion);
  a.support = (a.coefficients.array() != 0.0).matrix();
  a.nonzero = static_cast<int>(a.support.count());
  a.iterations = iterations;
  a.samples = static_cast<int>(n);
  const Eigen::MatrixXd residual = y - theta * a.coefficients.transpose();
  a.rmse = (residual.colwise().squaredNorm().transpose() / static_cast<double>(n)).cwiseSqrt();
  a.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace sindyrl
