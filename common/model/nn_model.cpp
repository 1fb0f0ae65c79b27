#include "model/nn_model.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>

#include "core/error.hpp"

namespace sindyrl {
namespace {

constexpr Eigen::Index kEvalChunk = 1024;
// Rows per pass of Derivative through all layers: 64 × 64 floats of activations are 16 KiB,
// so a layer's input and output stay in L1 next to a 64 × 64 weight matrix.
constexpr long kInferenceChunk = 96;

// n floats in a caller-owned double buffer (grown, never shrunk), 64-byte aligned.
float* FloatScratch(Eigen::MatrixXd* m, size_t n) {
  const Eigen::Index doubles = static_cast<Eigen::Index>((n + 1) / 2 + 8);
  if (m->size() < doubles) m->resize(doubles, 1);
  const auto p = (reinterpret_cast<std::uintptr_t>(m->data()) + 63) & ~std::uintptr_t{63};
  return reinterpret_cast<float*>(p);
}

// Column means and standard deviations (population, as sklearn's StandardScaler); a column
// with no spread keeps scale 1 so it passes through unchanged.
void Statistics(const Eigen::MatrixXd& m, Eigen::RowVectorXd* mean, Eigen::RowVectorXd* scale) {
  *mean = m.colwise().mean();
  *scale = ((m.rowwise() - *mean).array().square().colwise().mean()).sqrt().matrix();
  for (Eigen::Index j = 0; j < scale->size(); ++j) {
    if (!((*scale)(j) > 1e-8)) (*scale)(j) = 1.0;
  }
}

std::string Architecture(const std::vector<int>& layers) {
  std::string s;
  for (size_t i = 0; i < layers.size(); ++i) {
    if (i) s += '-';  // not ("-" + ...): GCC 12 warns falsely there (-Wrestrict, bug 105329)
    s += std::to_string(layers[i]);
  }
  return s + " relu, linear output";
}

}  // namespace

Issue NnOptions::Validate() const {
  if (hidden.empty() || static_cast<int>(hidden.size()) > kMaxHiddenLayers) {
    return FieldIssue{"hidden",
                      "must list 1 to " + std::to_string(kMaxHiddenLayers) + " hidden layer sizes"};
  }
  for (size_t i = 0; i < hidden.size(); ++i) {
    if (hidden[i] < 1 || hidden[i] > kMaxUnits) {
      return FieldIssue{"hidden[" + std::to_string(i) + "]", IntegerRange(1, kMaxUnits)};
    }
  }
  if (!(lr > 0 && lr <= 1)) return FieldIssue{"lr", "must be a number in (0, 1]"};
  if (batch_size < 1 || batch_size > 65536) return FieldIssue{"batch_size", IntegerRange(1, 65536)};
  if (steps < 0 || steps > 1000000) return FieldIssue{"steps", IntegerRange(0, 1000000)};
  if (first_steps < 1 || first_steps > 1000000) {
    return FieldIssue{"first_steps", IntegerRange(1, 1000000)};
  }
  return std::nullopt;
}

// ---- NnModel ----

NnModel::NnModel(Mlp network, int state_dim, int action_dim, NnFitReport report)
    : net_(std::move(network)), nx_(state_dim), nu_(action_dim), report_(std::move(report)) {
  if (net_.num_layers() < 1 || net_.input_dim() != nx_ + nu_ || net_.output_dim() != nx_) {
    ThrowInvalid("an nn model's network must map state and action to the state's derivative");
  }
  fast_ = MlpF32(net_);
}

void NnModel::Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double /*t*/,
                         Eigen::MatrixXd* xdot, ModelScratch* scratch) const {
  const Eigen::Index n = x.rows();
  if (x.cols() != nx_ || u.cols() != nu_ || u.rows() != n) {
    ThrowInvalid("nn model: x must be n × " + std::to_string(nx_) + " and u n × " +
                 std::to_string(nu_));
  }
  xdot->resize(n, nx_);
  if (n == 0) return;
  const long in = nx_ + nu_, out_p = fast_.padded_output_dim();
  const long chunk = std::min<long>(n, kInferenceChunk);
  const size_t z_floats = static_cast<size_t>((chunk * in + 15) / 16 * 16);
  const size_t y_floats = static_cast<size_t>((chunk * out_p + 15) / 16 * 16);
  if (scratch->buffers.empty()) scratch->buffers.resize(1);
  float* z = FloatScratch(&scratch->buffers[0], z_floats + y_floats + fast_.ScratchFloats(chunk));
  float* y = z + z_floats;
  float* work = y + y_floats;
  for (long r = 0; r < n; r += chunk) {
    const long c = std::min(chunk, n - r);
    for (long j = 0; j < nx_; ++j) {
      for (long i = 0; i < c; ++i) z[i * in + j] = static_cast<float>(x(r + i, j));
    }
    for (long j = 0; j < nu_; ++j) {
      for (long i = 0; i < c; ++i) z[i * in + nx_ + j] = static_cast<float>(u(r + i, j));
    }
    fast_.Forward(z, in, c, y, out_p, work);
    for (long j = 0; j < nx_; ++j) {
      for (long i = 0; i < c; ++i) (*xdot)(r + i, j) = y[i * out_p + j];
    }
  }
}

void NnModel::Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double /*t*/,
                       Eigen::MatrixXd* a, Eigen::MatrixXd* b) const {
  if (x.size() != nx_ || u.size() != nu_) {
    throw Error(ErrorCode::kInternal, "NnModel::Jacobian: x or u does not fit the model");
  }
  Eigen::VectorXd z(nx_ + nu_);
  z << x, u;
  const Eigen::MatrixXd j = net_.InputJacobian(z);
  *a = j.leftCols(nx_);
  *b = j.rightCols(nu_);
}

// ---- NnTrainer ----

NnTrainer::NnTrainer(int state_dim, int action_dim, const NnOptions& options)
    : nx_(state_dim), nu_(action_dim), options_(options), rng_(options.seed) {
  if (const Issue issue = options_.Validate()) throw FieldError(*issue);
  if (nx_ < 1 || nu_ < 0) ThrowInvalid("an nn model needs at least one state");
}

std::shared_ptr<const NnModel> NnTrainer::Fit(const TransitionBatch& window, double dt) {
  if (!(dt > 0 && std::isfinite(dt))) ThrowInvalid("dt must be a finite number > 0");
  return Fit(window.x, window.u, (window.x_next - window.x) / dt);
}

std::shared_ptr<const NnModel> NnTrainer::Fit(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u,
                                              const Eigen::MatrixXd& xdot) {
  const auto start = std::chrono::steady_clock::now();
  const Eigen::Index n = x.rows();
  if (x.cols() != nx_ || u.cols() != nu_ || xdot.cols() != nx_ || u.rows() != n ||
      xdot.rows() != n) {
    ThrowInvalid("nn fit: x, u and xdot must have one row per sample and " + std::to_string(nx_) +
                 ", " + std::to_string(nu_) + " and " + std::to_string(nx_) + " columns");
  }
  if (!x.allFinite() || !u.allFinite() || !xdot.allFinite()) {
    ThrowInvalid("nn fit: the window must contain only finite numbers");
  }
  if (n < kMinSamples) {
    throw Error(ErrorCode::kNotReady, "the fit window holds " + std::to_string(n) +
                                          " transitions; the nn model needs at least " +
                                          std::to_string(kMinSamples));
  }

  Eigen::MatrixXd z(n, nx_ + nu_);
  z << x, u;
  Eigen::RowVectorXd in_mean, in_scale, out_mean, out_scale;
  Statistics(z, &in_mean, &in_scale);
  Statistics(xdot, &out_mean, &out_scale);

  const bool first = fits_ == 0;
  if (first) {
    std::vector<int> sizes{nx_ + nu_};
    sizes.insert(sizes.end(), options_.hidden.begin(), options_.hidden.end());
    sizes.push_back(nx_);
    net_ = Mlp(sizes, options_.init, &rng_);
    AdamOptions adam;
    adam.lr = options_.lr;
    adam_ = Adam(net_, adam);
    in_mean_ = in_mean;
    in_scale_ = in_scale;
    out_mean_ = out_mean;
    out_scale_ = out_scale;
  } else {
    Restandardise(in_mean, in_scale, out_mean, out_scale);
  }
  z = (z.rowwise() - in_mean_).array().rowwise() / in_scale_.array();
  const Eigen::MatrixXd y = (xdot.rowwise() - out_mean_).array().rowwise() / out_scale_.array();

  const double count = static_cast<double>(n) * nx_;
  const double initial_loss = SquaredErrors(z, y).sum() / count;

  // Shuffled passes over the window (as a data loader does); a window smaller than a
  // minibatch is used whole.
  const int steps = first ? options_.first_steps : options_.steps;
  const Eigen::Index b = std::min<Eigen::Index>(options_.batch_size, n);
  order_.resize(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) order_[static_cast<size_t>(i)] = i;
  size_t cursor = order_.size();
  zb_.resize(b, z.cols());
  yb_.resize(b, y.cols());
  for (int s = 0; s < steps; ++s) {
    if (cursor + static_cast<size_t>(b) > order_.size()) {
      for (size_t i = order_.size() - 1; i > 0; --i) {
        std::swap(order_[i], order_[static_cast<size_t>(rng_.NextU64() % (i + 1))]);
      }
      cursor = 0;
    }
    for (Eigen::Index i = 0; i < b; ++i) {
      const Eigen::Index row = order_[cursor++];
      zb_.row(i) = z.row(row);
      yb_.row(i) = y.row(row);
    }
    const auto out = net_.Forward(zb_, &ws_);
    MseLoss(out, yb_, &dy_);
    net_.Backward(zb_, dy_, &ws_, &grads_);
    adam_.Step(grads_, &net_);
  }

  const Eigen::RowVectorXd sse = SquaredErrors(z, y);
  ++fits_;
  NnFitReport report;
  report.layers = net_.sizes();
  report.architecture = Architecture(report.layers);
  report.parameters = net_.num_parameters();
  report.samples = n;
  report.steps = steps;
  report.total_steps = total_steps();
  report.fit_index = fits_;
  report.initial_loss = initial_loss;
  report.loss = sse.sum() / count;
  report.rmse = ((sse.array() / static_cast<double>(n)).sqrt() * out_scale_.array()).transpose();
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return std::make_shared<const NnModel>(InDataUnits(), nx_, nu_, std::move(report));
}

void NnTrainer::Restandardise(const Eigen::RowVectorXd& in_mean, const Eigen::RowVectorXd& in_scale,
                              const Eigen::RowVectorXd& out_mean,
                              const Eigen::RowVectorXd& out_scale) {
  MlpParameters& p = *net_.mutable_layers();
  MlpParameters& m = *adam_.mutable_m();
  MlpParameters& v = *adam_.mutable_v();
  // Input z̃' = (z − μ')/s' feeds W' = diag(s'/s)·W with b' = b + ((μ' − μ)/s)·W.
  DenseLayer& first = p.front();
  first.b += ((in_mean - in_mean_).array() / in_scale_.array()).matrix() * first.w;
  for (Eigen::Index i = 0; i < first.w.rows(); ++i) {
    const double k = in_scale(i) / in_scale_(i);
    first.w.row(i) *= k;
    // Adam's moments follow the gradient's scale (1/k), so its steps keep their size.
    m.front().w.row(i) /= k;
    v.front().w.row(i) /= k * k;
  }
  // Output ŷ' = (ŷ·σ + μ − μ')/σ': W' = W·diag(σ/σ'), b' = (b·σ + μ − μ')/σ'.
  DenseLayer& last = p.back();
  last.b = ((last.b.array() * out_scale_.array() + out_mean_.array() - out_mean.array()) /
            out_scale.array())
               .matrix();
  for (Eigen::Index j = 0; j < last.w.cols(); ++j) {
    const double c = out_scale_(j) / out_scale(j);
    last.w.col(j) *= c;
    m.back().w.col(j) *= c;
    v.back().w.col(j) *= c * c;
  }
  in_mean_ = in_mean;
  in_scale_ = in_scale;
  out_mean_ = out_mean;
  out_scale_ = out_scale;
}

Eigen::RowVectorXd NnTrainer::SquaredErrors(const Eigen::MatrixXd& z, const Eigen::MatrixXd& y) {
  Eigen::RowVectorXd sse = Eigen::RowVectorXd::Zero(y.cols());
  for (Eigen::Index r = 0; r < z.rows(); r += kEvalChunk) {
    const Eigen::Index c = std::min(kEvalChunk, z.rows() - r);
    const auto out = net_.Forward(z.middleRows(r, c), &ws_);
    sse += (out - y.middleRows(r, c)).array().square().colwise().sum().matrix();
  }
  return sse;
}

Mlp NnTrainer::InDataUnits() const {
  Mlp raw = net_;
  MlpParameters& p = *raw.mutable_layers();
  // ŷ = ((z − μ)/s)·W + b  ⇒  raw W = diag(1/s)·W, raw b = b − (μ/s)·W.
  DenseLayer& first = p.front();
  const Eigen::RowVectorXd shift = (in_mean_.array() / in_scale_.array()).matrix();
  first.b -= shift * first.w;
  for (Eigen::Index i = 0; i < first.w.rows(); ++i) first.w.row(i) /= in_scale_(i);
  // ẋ = ŷ·σ + μ.
  DenseLayer& last = p.back();
  for (Eigen::Index j = 0; j < last.w.cols(); ++j) last.w.col(j) *= out_scale_(j);
  last.b = (last.b.array() * out_scale_.array() + out_mean_.array()).matrix();
  return raw;
}

void NnTrainer::Resume(const NnModel& last) {
  const Mlp& net = last.network();
  if (net.input_dim() != nx_ + nu_ || net.output_dim() != nx_) {
    ThrowInvalid("NnTrainer::Resume: the network does not fit this trainer's dimensions");
  }
  net_ = net;  // in data units: identity standardisation below
  AdamOptions adam;
  adam.lr = options_.lr;
  adam_ = Adam(net_, adam);
  in_mean_ = Eigen::RowVectorXd::Zero(nx_ + nu_);
  in_scale_ = Eigen::RowVectorXd::Ones(nx_ + nu_);
  out_mean_ = Eigen::RowVectorXd::Zero(nx_);
  out_scale_ = Eigen::RowVectorXd::Ones(nx_);
  fits_ = std::max<int64_t>(1, last.report().fit_index);
  resumed_steps_ = last.report().total_steps;
  rng_.Seed(options_.seed ^ (0x9e3779b97f4a7c15ULL * static_cast<uint64_t>(fits_)));
}

}  // namespace sindyrl
