#pragma once
// Receding-horizon planners over a DynamicsModel. A planner is stateful (its count of plans,
// which keys its random draws, and, for CEM, the warm-start plan) and belongs to one session;
// the model it plans with is immutable and may be shared.
//
// Rollouts step a continuous model by explicit Euler (the default) or classical RK4,
// x_{k+1} = x_k + dt·f(x_k, u_k, t_k), and iterate a discrete model's map, batched over the
// whole population, with every angle pair (cos, sin) put back on the unit circle after each
// step. The cost of a sequence is Σ_{k=0}^{H−1} ℓ(x_k, u_k, t0 + k·dt). A rollout whose state
// or cost turns non-finite gets cost +∞, so it can never be chosen over a finite one.
//
// A model with a kernel form (DynamicsModel::kernel_form: sparse models, explicit or mass-matrix
// up to 3 velocities) is rolled out by the fused kernel (rollout_kernel.hpp): only the terms its
// coefficients use, vectorised, the instruction set chosen at run time. Any other model goes
// through its Derivative (the generic path). Both give, for a row, bits that depend on that row
// alone, so a plan is the same on one thread or two.

#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/angle_pair.hpp"
#include "core/error.hpp"
#include "core/philox.hpp"
#include "cost/cost.hpp"
#include "model/dynamics_model.hpp"
#include "nn/kernel_isa.hpp"

namespace sindyrl {

struct ControlProblem {
  double dt = 0.05;
  Eigen::VectorXd u_low, u_high;
  std::vector<AnglePair> angles;
  Cost cost;
};

// How a continuous model is stepped (a discrete model's map is iterated whatever this says).
enum class Integrator { kEuler, kRk4 };
const char* IntegratorName(Integrator integrator);  // "euler", "rk4"

// How a planner uses an ensemble's members (a model with ensemble_size() > 0; a single model
// plans as kAggregate whatever this says). PETS's names:
//   kAggregate  the aggregated model (the ensemble's own Derivative);
//   kTsInf      P particles per candidate, particle p through member p mod M for the whole
//               rollout; the candidate's cost is the particles' mean;
//   kTs1        P particles per candidate, each with a member drawn afresh at every step;
//   kMeanStd    every member rolls every candidate; cost = mean + κ·std over the members.
enum class Uncertainty { kAggregate, kTsInf, kTs1, kMeanStd };
const char* UncertaintyName(Uncertainty mode);  // "aggregate", "tsinf", "ts1", "mean_std"

// What a diverged copy (a particle or member whose rollout cost +∞) does to its candidate. A
// policy of its own so it can change without touching the rollouts (AggregateCosts).
//   kAnyDiverged   the candidate costs +∞ (as for a single model: never choose a sequence some
//                  member says blows up);
//   kDropDiverged  the statistics of the finite copies; +∞ only if none is finite.
enum class DivergencePolicy { kAnyDiverged, kDropDiverged };

// iLQR only (planner/ilqr.hpp). Regularization: μ added to Q_uu's diagonal, from `initial`,
// × factor when a backward pass fails or a line search finds no decrease, ÷ factor when one
// does, within [min, max].
struct IlqrOptions {
  enum class Init { kZero, kSampling };
  // What a plan after the first starts from: the previous plan's actions shifted one step
  // (open loop), or its local policy ū + K·(x − x̄) shifted one step and rolled from the new
  // state (closed loop; what an unstable system needs, planner/ilqr.hpp).
  enum class WarmStart { kActions, kPolicy };
  struct Regularization {
    double initial = 1.0;
    double factor = 2.0;
    double min = 1e-6;
    double max = 1e6;
  };
  int iterations = 2;
  int line_search_steps = 10;  // step sizes log-spaced from 1 down to min_step
  double min_step = 1e-3;
  Regularization regularization;
  Init init = Init::kZero;  // the first plan (and after Reset); later ones the previous, shifted
  WarmStart warm_start = WarmStart::kActions;

  Issue Validate() const;  // "iterations", "regularization.min", ...
};
const char* IlqrInitName(IlqrOptions::Init init);         // "zero", "sampling"
const char* IlqrWarmStartName(IlqrOptions::WarmStart w);  // "actions", "policy"

// CEM only (planner/cem.hpp). On the wire these are planner.iterations etc., flat.
struct CemOptions {
  int iterations = 5;
  int elites = 0;         // 0: max(2, population / 10)
  double alpha = 0.1;     // smoothing: new = alpha·old + (1 − alpha)·elite statistic
  double init_std = 0.5;  // initial std as a fraction of (high − low)
  double min_std = 0.0;   // floor on the std (same units as the action)

  Issue Validate(int population) const;  // "iterations", "elites", ...
};

struct PlannerOptions {
  // A new kind: a row in planner_kinds.cpp (and its name in PlannerKindName).
  enum class Kind { kRandomShooting, kCem, kIlqr };
  Kind kind = Kind::kRandomShooting;
  int horizon = 30;
  int population = 500;
  uint64_t seed = 1;
  CemOptions cem;  // kCem only
  // Rollouts and ensembles.
  Integrator integrator = Integrator::kEuler;
  Uncertainty uncertainty = Uncertainty::kAggregate;
  int particles = 20;  // tsinf, ts1
  double kappa = 1.0;  // mean_std
  DivergencePolicy divergence = DivergencePolicy::kAnyDiverged;
  IlqrOptions ilqr;  // kIlqr only (aggregate uncertainty only)

  Issue Validate() const;  // the first field that is wrong ("horizon"), or nothing
};

// The kind's name on the wire; the rest of what a kind is: planner/planner_kinds.hpp.
const char* PlannerKindName(PlannerOptions::Kind kind);

struct PlanResult {
  Eigen::VectorXd action;      // first action of the chosen sequence (within bounds)
  double expected_cost = 0.0;  // its predicted cost (+∞ if every rollout diverged)
  Eigen::MatrixXd plan;        // horizon × nu, the chosen sequence
  // iLQR only: the nominal states x̄_0..x̄_H ((horizon + 1) × nx, Rollout's of plan) and the
  // feedback gains K_t (nu × nx each): u_t = ū_t + K_t·(x − x̄_t).
  Eigen::MatrixXd states;
  std::vector<Eigen::MatrixXd> gains;
};

// ---- rollouts ------------------------------------------------------------------------------

// A population's action sequences, laid out for the kernels: action j of row r at step k at
// draw(k·nu + j)[r]; each draw's row of values is contiguous (ld ≥ rows, a multiple of 8).
class ActionTape {
 public:
  void Resize(Eigen::Index rows, int horizon, int nu);
  Eigen::Index rows() const { return rows_; }
  int horizon() const { return horizon_; }
  int nu() const { return nu_; }
  Eigen::Index ld() const { return ld_; }
  double* draw(int d) { return data_.data() + static_cast<Eigen::Index>(d) * ld_; }
  const double* draw(int d) const { return data_.data() + static_cast<Eigen::Index>(d) * ld_; }
  double& at(Eigen::Index r, int k, int j) { return draw(k * nu_ + j)[r]; }
  double at(Eigen::Index r, int k, int j) const { return draw(k * nu_ + j)[r]; }
  Eigen::MatrixXd Sequence(Eigen::Index r) const;  // horizon × nu
  const double* const* steps() const { return steps_.data(); }

 private:
  Eigen::Index rows_ = 0, ld_ = 0;
  int horizon_ = 0, nu_ = 0;
  std::vector<double> data_;
  std::vector<const double*> steps_;
};

// Action j of row r at step k at steps[k][j·ld + r] (a tape, or a step-per-matrix population).
struct ActionView {
  const double* const* steps = nullptr;
  Eigen::Index rows = 0, ld = 0;
  int horizon = 0, nu = 0;
};
ActionView ViewOf(const ActionTape& tape);

// Copies of the candidates, each rolled through one member. Member ≥ 0: that member of an
// ensemble; kAggregateMember: the model itself; kDrawnMember: a member drawn for every row
// and step from `member_draws` (purpose kMember, counter row copy·n + candidate).
constexpr int kAggregateMember = -1;
constexpr int kDrawnMember = -2;
struct RolloutBatch {
  std::vector<int> members;  // one per copy
  DrawStream member_draws;
};

enum class RolloutPath { kAuto, kKernel, kGeneric };

struct RolloutOptions {
  Integrator integrator = Integrator::kEuler;
  RolloutPath path = RolloutPath::kAuto;  // kAuto: the kernel where the model has a form
  std::optional<nn::KernelIsa> isa;       // the kernel's path; default ActiveKernelIsa()
  int threads = 0;                        // 0: as SetRolloutThreads says
};

struct RolloutScratch;  // rollout.cpp: per-thread buffers

// Per-planner scratch for batched rollouts.
struct RolloutWorkspace {
  std::shared_ptr<RolloutScratch> scratch;
};

// threads 0 (the default): the second core (planner/parallel.hpp) once an evaluation has enough
// row-steps to pay for handing work over; 1: always one; n ≥ 2: up to n whenever there are two
// work items (for tests). Results are the same bits whatever this says.
void SetRolloutThreads(int threads);
int RolloutThreads();

// Puts each (cos, sin) pair of every row back on the unit circle (the generic path's
// projection; the kernel's is the same up to rounding).
void ProjectAngles(const std::vector<AnglePair>& angles, Eigen::MatrixXd* x);

// costs: rows × copies, column s the candidates through copy s; +∞ where a state or the cost
// turned non-finite. terminal (optional): resized (rows·copies) × nx, row s·rows + r the state
// of candidate r through copy s after its last action (a terminal cost's input; that state's
// finiteness then counts too).
void EvaluateBatch(const DynamicsModel& model, const ControlProblem& problem,
                   const Eigen::VectorXd& x0, double t0, const ActionView& actions,
                   const RolloutBatch& batch, const RolloutOptions& options, Eigen::MatrixXd* costs,
                   RolloutWorkspace* workspace, Eigen::MatrixXd* terminal = nullptr);

// actions[k] is the population's action at step k (n × nu). costs resized to n; terminal as
// EvaluateBatch's.
void EvaluateSequences(const DynamicsModel& model, const ControlProblem& problem,
                       const Eigen::VectorXd& x0, double t0,
                       const std::vector<Eigen::MatrixXd>& actions, Eigen::VectorXd* costs,
                       RolloutWorkspace* workspace, Integrator integrator = Integrator::kEuler,
                       Eigen::MatrixXd* terminal = nullptr);

// One sequence u (H × nu) from x0: returns the H + 1 states (first row x0), the rollout the
// planner's (the same kernel where the model has a form: the same bits as that row in a plan).
Eigen::MatrixXd Rollout(const DynamicsModel& model, const ControlProblem& problem,
                        const Eigen::VectorXd& x0, double t0, const Eigen::MatrixXd& u,
                        Integrator integrator = Integrator::kEuler);

// ---- uncertainty ---------------------------------------------------------------------------

// The copies a mode rolls for an ensemble of `members` (0: a single model → one aggregate copy)
// and how many particles each stands for: tsinf rolls each distinct member of its P particles
// once (a fixed member's particles are the same rollout), weighted by how many share it.
struct UncertaintyBatch {
  Uncertainty mode = Uncertainty::kAggregate;
  RolloutBatch batch;
  std::vector<double> weights;  // per copy
};
UncertaintyBatch MakeUncertaintyBatch(Uncertainty mode, int members, int particles,
                                      const DrawStream& member_draws);

// Candidate costs from copy costs (rows × copies): the weighted mean (aggregate, tsinf, ts1), or
// mean + κ·std (population std) over the members (mean_std), with diverged copies as `policy`
// says.
void AggregateCosts(const Eigen::MatrixXd& copy_costs, const UncertaintyBatch& batch, double kappa,
                    DivergencePolicy policy, Eigen::VectorXd* costs);

// ---- planners ------------------------------------------------------------------------------

// A cost on the state after a plan's last action, added to each sequence's (Planner::Guide).
// x: n × nx → cost: n values; a non-finite one makes the sequence cost +∞.
class TerminalCost {
 public:
  virtual ~TerminalCost() = default;
  virtual void Evaluate(const Eigen::MatrixXd& x, Eigen::VectorXd* cost) const = 0;
  // ∂cost/∂x at one state (nx), for iLQR's backward pass (its Hessian is taken as 0); false
  // when the cost has none.
  virtual bool Gradient(const Eigen::VectorXd& x, Eigen::VectorXd* grad) const {
    (void)x, (void)grad;
    return false;
  }
};
using TerminalCostPtr = std::shared_ptr<const TerminalCost>;

class Planner {
 public:
  virtual ~Planner() = default;
  virtual PlanResult Plan(const DynamicsModel& model, const ControlProblem& problem,
                          const Eigen::VectorXd& x0, double t0) = 0;
  // Forgets any warm start (e.g. after the model changed a lot); keeps counting plans, so the
  // next plan's draws are new.
  virtual void Reset() = 0;
  // The next plan starts from `actions` (horizon × nu; another shape is ignored) instead of its
  // warm start: CEM's first mean, iLQR's first nominal, one more candidate for random shooting.
  // What dyna's guided act seeds the planner with (the policy's rollout). terminal (optional):
  // for that plan, terminal(x_H) is added to every sequence's cost, x_H the state after its
  // last action (the value network's −V); iLQR also starts its backward pass from its gradient
  // (a first-order terminal: the value's Hessian is taken as 0).

  virtual void Guide(const Eigen::MatrixXd& actions, TerminalCostPtr terminal) = 0;
};

std::unique_ptr<Planner> MakePlanner(const PlannerOptions& options);

}  // namespace sindyrl
