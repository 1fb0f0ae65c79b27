#pragma once
// A feed-forward network for batches (one sample per row, the DynamicsModel layout): hidden
// layers with ReLU (the default) or tanh, a linear output layer, backpropagation, and Adam. Layer l
// maps a_{l−1} (n × in) to a_l = a_{l−1}·W_l + b_l with W_l in × out, so a whole batch is one GEMM
// per layer and no transposes. Buffers live in caller-owned workspaces that grow to the largest
// batch seen and are then reused (views of their top rows), so a warm call does not allocate.

#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/random.hpp"

namespace sindyrl {

enum class WeightInit {
  kHeUniform,      // U(±√(6/fan_in)): keeps the scale of ReLU activations (He et al. 2015)
  kHeNormal,       // N(0, 2/fan_in)
  kXavierUniform,  // U(±√(6/(fan_in + fan_out)))
  kLecunUniform,   // U(±1/√fan_in), PyTorch's nn.Linear default
};

// The hidden layers' nonlinearity. ReLU is the NN model's and DQN's; tanh is the policies'
// (smooth, so a policy's gradient through a model has no kinks).
enum class Activation { kRelu, kTanh };
const char* ActivationName(Activation activation);  // "relu", "tanh"
std::optional<Activation> ParseActivation(std::string_view name);

// "he_uniform", "he_normal", "xavier_uniform", "lecun_uniform".
const char* WeightInitName(WeightInit init);
std::optional<WeightInit> ParseWeightInit(std::string_view name);

struct DenseLayer {
  Eigen::MatrixXd w;     // in × out
  Eigen::RowVectorXd b;  // 1 × out
};

// Per-layer parameters (or gradients, or Adam moments), layer 0 first.
using MlpParameters = std::vector<DenseLayer>;

// Activations of the last Forward (kept for Backward) and the backward pass's buffers.
struct MlpWorkspace {
  std::vector<Eigen::MatrixXd> a;      // a[l]: output of layer l
  std::vector<Eigen::MatrixXd> delta;  // delta[l]: dLoss/d(pre-activation of layer l)
};

class Mlp {
 public:
  Mlp() = default;
  // sizes: input, hidden..., output (at least two entries, each ≥ 1). Weights drawn from rng
  // in layer order, row-major within a layer; biases 0.
  Mlp(const std::vector<int>& sizes, WeightInit init, Rng* rng,
      Activation activation = Activation::kRelu);
  // Stored layers as they are (the store rebuilds a network so). ThrowInvalid unless there is
  // at least one layer, each bias is 1 × its layer's outputs and each layer reads the last's.
  Mlp(MlpParameters layers, Activation activation);

  Activation activation() const { return activation_; }
  int input_dim() const { return static_cast<int>(layers_.front().w.rows()); }
  int output_dim() const { return static_cast<int>(layers_.back().w.cols()); }
  int num_layers() const { return static_cast<int>(layers_.size()); }
  int max_width() const;  // the largest layer size, input included
  int64_t num_parameters() const;
  std::vector<int> sizes() const;
  const MlpParameters& layers() const { return layers_; }
  MlpParameters* mutable_layers() { return &layers_; }

  // Runs the n rows of x through the network. activations must hold num_layers() matrices;
  // each grows to n rows if smaller (never shrinks). Returns the n × output_dim() output, a
  // view into activations.back() valid until the buffers are next used.
  Eigen::Block<Eigen::MatrixXd> Forward(const Eigen::Ref<const Eigen::MatrixXd>& x,
                                        std::span<Eigen::MatrixXd> activations) const;
  Eigen::Block<Eigen::MatrixXd> Forward(const Eigen::Ref<const Eigen::MatrixXd>& x,
                                        MlpWorkspace* ws) const;

  // Gradients of a loss whose derivative with respect to the output of the last
  // Forward(x, ws) is dy (n × output_dim()). grads is resized to the layers' shapes and
  // overwritten; dx (n × input_dim()), if given, receives dLoss/dx.
  void Backward(const Eigen::Ref<const Eigen::MatrixXd>& x,
                const Eigen::Ref<const Eigen::MatrixXd>& dy, MlpWorkspace* ws, MlpParameters* grads,
                Eigen::MatrixXd* dx = nullptr) const;

  // ∂y/∂x at one input x (input_dim()): output_dim() × input_dim(), exact, by backpropagating
  // every output at once through the layers (a ReLU passes the gradient where its output is
  // positive, as Backward does; tanh scales it by 1 − a²).
  Eigen::MatrixXd InputJacobian(const Eigen::VectorXd& x) const;

 private:
  MlpParameters layers_;
  Activation activation_ = Activation::kRelu;
};

// Mean of (y − target)² over all elements; dy (if given) receives its gradient.
double MseLoss(const Eigen::Ref<const Eigen::MatrixXd>& y,
               const Eigen::Ref<const Eigen::MatrixXd>& target, Eigen::MatrixXd* dy);

struct AdamOptions {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
};

// Adam as PyTorch implements it (bias-corrected moments, ε added to the corrected √v).
class Adam {
 public:
  Adam() = default;
  Adam(const Mlp& net, AdamOptions options);  // zero moments shaped like net

  void Step(const MlpParameters& grads, Mlp* net);
  int64_t steps() const { return steps_; }
  const AdamOptions& options() const { return options_; }
  // Moments, for callers that re-parameterise the network (see NnTrainer).
  MlpParameters* mutable_m() { return &m_; }
  MlpParameters* mutable_v() { return &v_; }

 private:
  AdamOptions options_;
  MlpParameters m_, v_;
  int64_t steps_ = 0;
};

}  // namespace sindyrl
