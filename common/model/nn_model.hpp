#pragma once
// model.kind "nn": a feed-forward network predicting ẋ from (x, u), the study's neural-network
// dynamics model. NnTrainer owns the mutable network and its Adam state; each Fit trains on
// the refit window (inputs and targets standardised by that window's statistics) and
// publishes an immutable NnModel snapshot, so planners keep using the previous one meanwhile.
// The first fit starts from seeded random weights; later fits continue from the current
// weights for fewer steps, which keeps online adaptation cheap.

#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/random.hpp"
#include "model/dynamics_model.hpp"
#include "model/model_kind.hpp"
#include "nn/mlp.hpp"
#include "nn/mlp_f32.hpp"
#include "replay/replay_buffer.hpp"

namespace sindyrl {

struct NnOptions {
  std::vector<int> hidden = {64, 64};  // ReLU layers; the output layer is linear
  double lr = 1e-3;                    // Adam
  int batch_size = 64;                 // minibatches drawn from the refit window
  int steps = 200;                     // gradient steps per refit, from the current weights
  int first_steps = 1000;              // gradient steps of the first fit, from fresh weights
  WeightInit init = WeightInit::kHeUniform;
  uint64_t seed = 1;

  static constexpr int kMaxHiddenLayers = 8;
  static constexpr int kMaxUnits = 1024;
  Issue Validate() const;  // the first field that is wrong ("hidden[1]"), or nothing
};

// What one fit did. Losses are mean squared errors in standardised units over the window.
struct NnFitReport {
  std::vector<int> layers;   // input, hidden..., output sizes
  std::string architecture;  // e.g. "4-64-64-2 relu, linear output"
  int64_t parameters = 0;
  int64_t samples = 0;        // rows of the window
  int steps = 0;              // gradient steps of this fit
  int64_t total_steps = 0;    // since the trainer was created
  int64_t fit_index = 0;      // 1 for the first fit
  double initial_loss = 0.0;  // before this fit's steps (continuing fits: the old weights)
  double loss = 0.0;          // after them
  Eigen::VectorXd rmse;       // per state, in units of ẋ, after training
  double seconds = 0.0;
};

class NnModel final : public DynamicsModel {
 public:
  // network maps (x, u), states then actions, to ẋ in the data's own units.
  NnModel(Mlp network, int state_dim, int action_dim, NnFitReport report);

  std::string kind() const override { return ModelKindName(ModelKind::kNn); }
  int state_dim() const override { return nx_; }
  int action_dim() const override { return nu_; }
  // Autonomous (ignores t). Evaluates the float32 copy of the network (inputs rounded to
  // float, outputs widened back; relative error ~1e-6 against network()), on the best kernel
  // path of the CPU: the same bits on every path. Uses scratch->buffers[0]; allocation-free
  // once warm.
  void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::MatrixXd* xdot, ModelScratch* scratch) const override;

  // The double-precision network's exact Jacobian (backpropagation through its layers). Derivative
  // evaluates its float32 copy, the same function to ~1e-6; away from a ReLU's kink (a set of
  // measure zero) the two are the same piecewise-linear map, so this is its derivative too.
  void Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t, Eigen::MatrixXd* a,
                Eigen::MatrixXd* b) const override;

  const Mlp& network() const { return net_; }
  const NnFitReport& report() const { return report_; }

 private:
  Mlp net_;
  int nx_, nu_;
  NnFitReport report_;
  MlpF32 fast_;  // what Derivative evaluates
};

// Not thread-safe: the session serialises fits. Snapshots it returned stay valid and
// unchanged.
class NnTrainer {
 public:
  static constexpr int kMinSamples = 2;

  // Throws FieldError with options.Validate()'s issue.
  NnTrainer(int state_dim, int action_dim, const NnOptions& options);

  // One sample per row: x n × nx, u n × nu, xdot n × nx (finite). Error(kInvalidArgument)
  // on a bad shape or value, Error(kNotReady) below kMinSamples rows.
  std::shared_ptr<const NnModel> Fit(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u,
                                     const Eigen::MatrixXd& xdot);
  // Targets are the forward differences (x_next − x)/dt, as for the sparse models.
  std::shared_ptr<const NnModel> Fit(const TransitionBatch& window, double dt);

  const NnOptions& options() const { return options_; }
  int64_t fits() const { return fits_; }
  int64_t total_steps() const { return resumed_steps_ + adam_.steps(); }

  // A restarted daemon's trainer: continues from `last`'s network (in data units, so the
  // next fit restandardises it like any other) with its fit and step counts, fresh Adam
  // moments and a generator reseeded from (seed, fits). Not bitwise the trainer that published
  // `last`: the next fit is a continuing fit from the same weights.
  void Resume(const NnModel& last);

 private:
  // Moves to the statistics of the new window without changing the function in data units.
  void Restandardise(const Eigen::RowVectorXd& in_mean, const Eigen::RowVectorXd& in_scale,
                     const Eigen::RowVectorXd& out_mean, const Eigen::RowVectorXd& out_scale);
  // Per-output sum of squared errors over the window (standardised units).
  Eigen::RowVectorXd SquaredErrors(const Eigen::MatrixXd& z, const Eigen::MatrixXd& y);
  Mlp InDataUnits() const;

  int nx_, nu_;
  NnOptions options_;
  Rng rng_;
  Mlp net_;  // in standardised units
  Adam adam_;
  Eigen::RowVectorXd in_mean_, in_scale_, out_mean_, out_scale_;
  int64_t fits_ = 0;
  int64_t resumed_steps_ = 0;  // Adam steps before Resume

  MlpWorkspace ws_;
  MlpParameters grads_;
  Eigen::MatrixXd zb_, yb_, dy_;
  std::vector<Eigen::Index> order_;
};

}  // namespace sindyrl
