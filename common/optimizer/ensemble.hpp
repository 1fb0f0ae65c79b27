#pragma once
// Ensembles of sparse fits (E-SINDy), with the semantics of PySINDy's EnsembleOptimizer: each
// of n_models members is the base optimizer (STLSQ or ridge, with its own unbias) fit on
//   bagging:           n_subset rows drawn from the n rows, with or without replacement
//                      (default n_subset: n with replacement, ⌊0.6·n⌋ without; a subset larger
//                      than n without replacement is n, as PySINDy does);
//   library ensemble:  the library less n_candidates_to_drop features drawn without
//                      replacement (the kept ones in index order; a member's dropped features
//                      have zero coefficients);
// and the served coefficients are the element-wise median of the members' (PySINDy's default,
// "bragging") or their mean. The draws come from a seeded Rng; a caller may give each member's
// rows and kept features instead, so another tool's ensemble is reproduced exactly.

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.hpp"
#include "core/random.hpp"
#include "optimizer/stlsq.hpp"

namespace sindyrl {

enum class EnsembleAggregate { kMedian, kMean };
const char* EnsembleAggregateName(EnsembleAggregate a);  // "median", "mean"
std::optional<EnsembleAggregate> ParseEnsembleAggregate(std::string_view name);

struct EnsembleOptions {
  int n_models = 20;
  bool bagging = true;
  bool replace = true;
  std::optional<int64_t> n_subset;  // none: PySINDy's default for `replace`
  bool library_ensemble = false;
  int n_candidates_to_drop = 1;
  EnsembleAggregate aggregate = EnsembleAggregate::kMedian;
  uint64_t seed = 0;

  Issue Validate() const;  // the first field that is wrong ("n_models"), or nothing
};

// Each member's rows (indices into the fit's rows, repeats allowed) and kept features (indices
// into the library). An empty list: that part is drawn (or, when its kind of ensembling is off,
// all rows / all features).
struct EnsembleDraws {
  std::vector<std::vector<int64_t>> rows;
  std::vector<std::vector<int>> features;
};

struct EnsembleFit {
  FitResult aggregate;                   // the served coefficients; rmse on all rows
  std::vector<Eigen::MatrixXd> members;  // n_models × (targets × features)
  Eigen::MatrixXd coefficients_std;      // population std over members, element-wise
  Eigen::MatrixXd inclusion;             // fraction of members with a nonzero coefficient
  EnsembleDraws draws;                   // what was used (given or drawn)
};

// One member's rows of n, drawn as FitEnsemble draws them (bagging off: every row in order),
// for fits that are not one Θ (the mass-matrix form's).
std::vector<int64_t> DrawMemberRows(const EnsembleOptions& options, int64_t n, Rng* rng);
// Given rows checked as FitEnsemble checks them (Error(kInvalidArgument) naming
// "ensemble.rows[i]"); features are the caller's to refuse or check.
void CheckGivenRows(const EnsembleDraws& given, const EnsembleOptions& options, int64_t n);

// theta: n × p, y: n × targets (already weighted, when the fit is). base fits one member.
// Error(kInvalidArgument) naming "ensemble.rows[i]" / "ensemble.features[i]" when given draws
// do not fit the data (wrong count, an index out of range, a repeated feature, no feature).
using MemberFit = std::function<FitResult(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y)>;
EnsembleFit FitEnsemble(const Eigen::MatrixXd& theta, const Eigen::MatrixXd& y,
                        const EnsembleOptions& options, const MemberFit& base, Rng* rng,
                        const EnsembleDraws* given = nullptr);

// The statistics of a set of members: median or mean, population std, inclusion probability.
void SummarizeMembers(const std::vector<Eigen::MatrixXd>& members, EnsembleAggregate aggregate,
                      Eigen::MatrixXd* center, Eigen::MatrixXd* stddev, Eigen::MatrixXd* inclusion);

}  // namespace sindyrl
