#pragma once
// The sparse policy (sindy-rl's sparse_policy/): the network policy distilled into a few terms
// of a polynomial library of the observations, u_j = Σ_f ξ_jf·θ_f(x), so it reads like the
// model's own equations and acts in a fraction of a microsecond. Fitted by STLSQ to the
// network's mean actions on states from surrogate rollouts of the network itself (with noise
// on the actions, so the states cover a tube around the policy's own trajectories), the
// threshold swept and the one with the smallest held-out error kept.

#include <Eigen/Dense>
#include <cstdint>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/random.hpp"
#include "library/feature_library.hpp"
#include "model/dynamics_model.hpp"
#include "planner/planner.hpp"
#include "policy/policy.hpp"

namespace sindyrl {

struct SparsePolicyOptions {
  LibraryOptions library = [] {
    LibraryOptions o;
    o.polynomial_degree = 3;
    return o;
  }();
  // The thresholds tried (in units of the action's half-range); the fit with the smallest
  // held-out error wins, among those with at most max_terms nonzero terms per action (errors
  // equal to rounding go to the fewer terms; none within max_terms: the fewest terms).
  std::vector<double> thresholds = {0.0, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3};
  int max_terms = 25;
  int samples = 4000;         // states collected from surrogate rollouts
  double action_noise = 0.3;  // std of the exploration added to the rollouts' actions (units of h)

  Issue Validate() const;  // "library.polynomial_degree", "thresholds[2]", "samples", ...
};

class SparsePolicy {
 public:
  SparsePolicy() = default;
  // A policy over `library` (built over the state names) with coefficients nu × features.
  SparsePolicy(FeatureLibrary library, Eigen::MatrixXd coefficients, Eigen::VectorXd u_low,
               Eigen::VectorXd u_high);

  bool empty() const { return coefficients_.size() == 0; }
  int action_dim() const { return static_cast<int>(coefficients_.rows()); }
  const FeatureLibrary& library() const { return library_; }
  const Eigen::MatrixXd& coefficients() const { return coefficients_; }  // nu × features
  std::vector<std::string> feature_names() const;
  // "u = -10.200 sin_th +  3.100 thdot" per action (the action's name on the left), the right
  // side as the models' equations print it (FormatEquation, PySINDy's format).
  std::vector<std::string> Equations(const std::vector<std::string>& action_names) const;
  int64_t nonzero() const;  // over all actions
  // The clipped action at x (one state), and for the rows of x.
  Eigen::VectorXd Act(const Eigen::VectorXd& x) const;
  void Act(const Eigen::MatrixXd& x, Eigen::MatrixXd* u) const;

 private:
  FeatureLibrary library_;
  Eigen::MatrixXd coefficients_;
  Eigen::VectorXd u_low_, u_high_;
  std::vector<int> active_;  // the features some action uses
};

struct SparsePolicyFit {
  SparsePolicy policy;
  double threshold = 0;
  double error = 0;  // held-out RMS error against the network's actions, in action units
};

// Collects states by rolling `policy` (mean + noise) in `model` for rollout_length steps from
// rows of starts, labels them with the network's mean actions, and fits the sparse policy.
// state_names name the library's inputs. Error(kInvalidArgument) for invalid options,
// Error(kNoSolution) when the rollouts give fewer than 10 finite states.
SparsePolicyFit FitSparsePolicy(const Policy& policy, const DynamicsModel& model,
                                const ControlProblem& problem, Integrator integrator,
                                const Eigen::MatrixXd& starts, int rollout_length,
                                const std::vector<std::string>& state_names,
                                const SparsePolicyOptions& options, Rng* rng);

}  // namespace sindyrl
