#include "nn/mlp.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/error.hpp"

namespace sindyrl {
namespace {

// Grows m to at least `rows` rows of exactly `cols` columns; keeps it when already big enough.
void Reserve(Eigen::MatrixXd* m, Eigen::Index rows, Eigen::Index cols) {
  if (m->rows() < rows || m->cols() != cols) m->resize(std::max(rows, m->rows()), cols);
}

double Draw(WeightInit init, int fan_in, int fan_out, Rng* rng) {
  switch (init) {
    case WeightInit::kHeUniform: {
      const double a = std::sqrt(6.0 / fan_in);
      return rng->Uniform(-a, a);
    }
    case WeightInit::kHeNormal:
      return rng->Normal(0.0, std::sqrt(2.0 / fan_in));
    case WeightInit::kXavierUniform: {
      const double a = std::sqrt(6.0 / (fan_in + fan_out));
      return rng->Uniform(-a, a);
    }
    case WeightInit::kLecunUniform: {
      const double a = 1.0 / std::sqrt(static_cast<double>(fan_in));
      return rng->Uniform(-a, a);
    }
  }
  return 0.0;
}

// tanh x = 1 − 2/(e^{2x} + 1) for n contiguous doubles, in place, two at a time through
// Eigen's vectorised exp (a fixed-size pair is one SSE2 packet; the odd last one is padded, so
// every value takes the same path: the activation adds no dependence on the batch's shape to
// the GEMMs' own summation order). libm's
// scalar tanh (Eigen's double tanh) was half of PPO's training time, SLEEF's SSE2 tanh more.
// Absolute error ~1e-16 (the relative error grows only where |x| < 1e-8, harmless for an
// activation); ±1 beyond |x| ≈ 19, never NaN for a finite x; baseline code, so the same bits
// on every x86-64.
// n values at p[0], p[stride], ...: two per packet exp. Each lane's value depends on its own
// input alone, so how the values are paired changes no bit.
void TanhInPlace(double* p, Eigen::Index n, Eigen::Index stride = 1) {
  const auto tanh2 = [](Eigen::Array2d v) { return (1.0 - 2.0 / ((2.0 * v).exp() + 1.0)).eval(); };
  Eigen::Index i = 0;
  for (; i + 2 <= n; i += 2) {
    double& a = p[i * stride];
    double& b = p[(i + 1) * stride];
    const Eigen::Array2d v = tanh2(Eigen::Array2d(a, b));
    a = v[0];
    b = v[1];
  }
  if (i < n) p[i * stride] = tanh2(Eigen::Array2d(p[i * stride], 0.0))[0];
}

// A hidden layer's output from its pre-activation, in place.
template <typename Block>
void Activate(Activation activation, Block&& h) {
  if (activation == Activation::kRelu) {
    h = h.cwiseMax(0.0);
  } else if (h.rows() == 1) {
    // One row (act's forward pass): pair the values across the columns, or every value would
    // take a packet exp of its own.
    TanhInPlace(&h.coeffRef(0, 0), h.cols(),
                h.cols() > 1 ? &h.coeffRef(0, 1) - &h.coeffRef(0, 0) : 1);
  } else {
    for (Eigen::Index c = 0; c < h.cols(); ++c) TanhInPlace(&h.coeffRef(0, c), h.rows());
  }
}

// The gradient at a hidden layer's pre-activation from the one at its output a, in place.
template <typename Grad, typename Out>
void ActivationBackward(Activation activation, const Out& a, Grad&& g) {
  if (activation == Activation::kRelu) {
    // ReLU passes the gradient only where its output was positive.
    g = (a.array() > 0.0).select(g, 0.0);
  } else {
    g.array() *= 1.0 - a.array().square();
  }
}

}  // namespace

const char* ActivationName(Activation activation) {
  return activation == Activation::kTanh ? "tanh" : "relu";
}

std::optional<Activation> ParseActivation(std::string_view name) {
  for (Activation a : {Activation::kRelu, Activation::kTanh}) {
    if (name == ActivationName(a)) return a;
  }
  return std::nullopt;
}

const char* WeightInitName(WeightInit init) {
  switch (init) {
    case WeightInit::kHeUniform:
      return "he_uniform";
    case WeightInit::kHeNormal:
      return "he_normal";
    case WeightInit::kXavierUniform:
      return "xavier_uniform";
    case WeightInit::kLecunUniform:
      return "lecun_uniform";
  }
  return "he_uniform";
}

std::optional<WeightInit> ParseWeightInit(std::string_view name) {
  for (WeightInit w : {WeightInit::kHeUniform, WeightInit::kHeNormal, WeightInit::kXavierUniform,
                       WeightInit::kLecunUniform}) {
    if (name == WeightInitName(w)) return w;
  }
  return std::nullopt;
}

Mlp::Mlp(const std::vector<int>& sizes, WeightInit init, Rng* rng, Activation activation)
    : activation_(activation) {
  if (sizes.size() < 2) ThrowInvalid("a network needs an input and an output size");
  for (int s : sizes) {
    if (s < 1) ThrowInvalid("every layer of a network needs at least one unit");
  }
  layers_.resize(sizes.size() - 1);
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    DenseLayer& layer = layers_[l];
    layer.w.resize(sizes[l], sizes[l + 1]);
    for (Eigen::Index i = 0; i < layer.w.rows(); ++i) {
      for (Eigen::Index j = 0; j < layer.w.cols(); ++j) {
        layer.w(i, j) = Draw(init, sizes[l], sizes[l + 1], rng);
      }
    }
    layer.b = Eigen::RowVectorXd::Zero(sizes[l + 1]);
  }
}

Mlp::Mlp(MlpParameters layers, Activation activation)
    : layers_(std::move(layers)), activation_(activation) {
  if (layers_.empty()) ThrowInvalid("a network needs at least one layer");
  for (size_t l = 0; l < layers_.size(); ++l) {
    const DenseLayer& d = layers_[l];
    if (d.w.rows() < 1 || d.w.cols() < 1 || d.b.size() != d.w.cols() ||
        (l > 0 && d.w.rows() != layers_[l - 1].w.cols())) {
      ThrowInvalid("a network whose layers do not fit together");
    }
  }
}

int Mlp::max_width() const {
  int w = input_dim();
  for (const DenseLayer& layer : layers_) w = std::max(w, static_cast<int>(layer.w.cols()));
  return w;
}

int64_t Mlp::num_parameters() const {
  int64_t n = 0;
  for (const DenseLayer& layer : layers_) n += layer.w.size() + layer.b.size();
  return n;
}

std::vector<int> Mlp::sizes() const {
  std::vector<int> s{input_dim()};
  for (const DenseLayer& layer : layers_) s.push_back(static_cast<int>(layer.w.cols()));
  return s;
}

Eigen::Block<Eigen::MatrixXd> Mlp::Forward(const Eigen::Ref<const Eigen::MatrixXd>& x,
                                           std::span<Eigen::MatrixXd> activations) const {
  if (activations.size() < layers_.size() || x.cols() != input_dim()) {
    throw Error(ErrorCode::kInternal, "network input or buffers do not match its layers");
  }
  const Eigen::Index n = x.rows();
  const int last = num_layers() - 1;
  for (int l = 0; l <= last; ++l) {
    const DenseLayer& layer = layers_[l];
    Eigen::MatrixXd& a = activations[l];
    Reserve(&a, n, layer.w.cols());
    auto h = a.topRows(n);
    if (l == 0) {
      h.noalias() = x * layer.w;
    } else {
      h.noalias() = activations[l - 1].topRows(n) * layer.w;
    }
    h.rowwise() += layer.b;
    if (l < last) Activate(activation_, h);
  }
  return activations[last].topRows(n);
}

Eigen::Block<Eigen::MatrixXd> Mlp::Forward(const Eigen::Ref<const Eigen::MatrixXd>& x,
                                           MlpWorkspace* ws) const {
  if (ws->a.size() < layers_.size()) ws->a.resize(layers_.size());
  return Forward(x, std::span<Eigen::MatrixXd>(ws->a));
}

void Mlp::Backward(const Eigen::Ref<const Eigen::MatrixXd>& x,
                   const Eigen::Ref<const Eigen::MatrixXd>& dy, MlpWorkspace* ws,
                   MlpParameters* grads, Eigen::MatrixXd* dx) const {
  const Eigen::Index n = x.rows();
  const int last = num_layers() - 1;
  grads->resize(layers_.size());
  if (ws->delta.size() < layers_.size()) ws->delta.resize(layers_.size());
  Reserve(&ws->delta[last], n, output_dim());
  ws->delta[last].topRows(n) = dy;
  for (int l = last; l >= 0; --l) {
    const auto d = ws->delta[l].topRows(n);
    DenseLayer& g = (*grads)[l];
    if (l == 0) {
      g.w.noalias() = x.transpose() * d;
    } else {
      g.w.noalias() = ws->a[l - 1].topRows(n).transpose() * d;
    }
    g.b = d.colwise().sum();
    if (l > 0) {
      Eigen::MatrixXd& prev = ws->delta[l - 1];
      Reserve(&prev, n, layers_[l].w.rows());
      auto p = prev.topRows(n);
      p.noalias() = d * layers_[l].w.transpose();
      ActivationBackward(activation_, ws->a[l - 1].topRows(n), p);
    } else if (dx) {
      dx->resize(n, input_dim());
      dx->noalias() = d * layers_[0].w.transpose();
    }
  }
}

Eigen::MatrixXd Mlp::InputJacobian(const Eigen::VectorXd& x) const {
  if (x.size() != input_dim()) {
    throw Error(ErrorCode::kInternal, "network input does not match its layers");
  }
  const int last = num_layers() - 1;
  std::vector<Eigen::RowVectorXd> a(layers_.size());
  for (int l = 0; l <= last; ++l) {
    const DenseLayer& layer = layers_[l];
    a[l] = (l == 0 ? Eigen::RowVectorXd(x.transpose()) : a[l - 1]) * layer.w + layer.b;
    if (l < last) Activate(activation_, a[l]);
  }
  // Row i: ∂y_i/∂(the current layer's input), from the output back to x.
  Eigen::MatrixXd g = Eigen::MatrixXd::Identity(output_dim(), output_dim());
  for (int l = last; l >= 0; --l) {
    g = g * layers_[l].w.transpose();
    if (l > 0) {
      for (Eigen::Index k = 0; k < g.cols(); ++k) {
        const double ak = a[l - 1](k);
        if (activation_ == Activation::kTanh) {
          g.col(k) *= 1.0 - ak * ak;
        } else if (!(ak > 0.0)) {
          g.col(k).setZero();
        }
      }
    }
  }
  return g;
}

double MseLoss(const Eigen::Ref<const Eigen::MatrixXd>& y,
               const Eigen::Ref<const Eigen::MatrixXd>& target, Eigen::MatrixXd* dy) {
  const double count = static_cast<double>(y.size());
  if (dy) {
    dy->resize(y.rows(), y.cols());
    *dy = (2.0 / count) * (y - target);
  }
  return (y - target).squaredNorm() / count;
}

Adam::Adam(const Mlp& net, AdamOptions options) : options_(options) {
  m_.resize(net.layers().size());
  for (size_t l = 0; l < m_.size(); ++l) {
    m_[l].w = Eigen::MatrixXd::Zero(net.layers()[l].w.rows(), net.layers()[l].w.cols());
    m_[l].b = Eigen::RowVectorXd::Zero(net.layers()[l].b.size());
  }
  v_ = m_;
}

void Adam::Step(const MlpParameters& grads, Mlp* net) {
  ++steps_;
  const double b1 = options_.beta1, b2 = options_.beta2;
  const double step = options_.lr / (1.0 - std::pow(b1, static_cast<double>(steps_)));
  const double root_bc2 = std::sqrt(1.0 - std::pow(b2, static_cast<double>(steps_)));
  MlpParameters& p = *net->mutable_layers();
  auto update = [&](auto& param, auto& m, auto& v, const auto& g) {
    m = b1 * m + (1.0 - b1) * g;
    v = b2 * v + (1.0 - b2) * g.cwiseAbs2();
    param.array() -= step * m.array() / (v.array().sqrt() / root_bc2 + options_.epsilon);
  };
  for (size_t l = 0; l < p.size(); ++l) {
    update(p[l].w, m_[l].w, v_[l].w, grads[l].w);
    update(p[l].b, m_[l].b, v_[l].b, grads[l].b);
  }
}

}  // namespace sindyrl
