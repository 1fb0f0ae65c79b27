// The float32 inference path of the NN model: every kernel path (baseline x86-64, AVX2,
// AVX-512) against Mlp::Forward in double, and against each other bit for bit.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "core/random.hpp"
#include "model/nn_model.hpp"
#include "nn/dense_kernel.hpp"
#include "nn/mlp.hpp"
#include "nn/mlp_f32.hpp"

namespace sindyrl {
namespace {

using nn::KernelIsa;

constexpr KernelIsa kAllIsas[] = {KernelIsa::kBaseline, KernelIsa::kAvx2, KernelIsa::kAvx512};

Mlp RandomNet(const std::vector<int>& sizes, uint64_t seed) {
  Rng rng(seed);
  Mlp net(sizes, WeightInit::kHeUniform, &rng);
  // Nonzero biases, some large enough to switch ReLUs off.
  for (DenseLayer& layer : *net.mutable_layers()) {
    for (Eigen::Index j = 0; j < layer.b.size(); ++j) layer.b(j) = rng.Uniform(-1.0, 1.0);
  }
  return net;
}

// Inputs that are exact floats, so both sides see the same numbers.
Eigen::MatrixXd RandomInputs(Eigen::Index n, Eigen::Index d, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd x(n, d);
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    x(i) = static_cast<float>(rng.Uniform(-3.0, 3.0));
  }
  return x;
}

// The network with |W|, |b| on |x|: bounds what rounding can do to each output.
Eigen::MatrixXd Magnitudes(const Mlp& net, const Eigen::MatrixXd& x) {
  Eigen::MatrixXd a = x.cwiseAbs();
  for (const DenseLayer& layer : net.layers()) {
    a = (a * layer.w.cwiseAbs()).rowwise() + layer.b.cwiseAbs();
  }
  return a;
}

struct FastResult {
  std::vector<float> y;  // n × padded output
  long ld = 0;
};

FastResult RunFast(const MlpF32& f, const Eigen::MatrixXd& x, KernelIsa isa) {
  const long n = x.rows(), in = x.cols();
  std::vector<float> xf(static_cast<size_t>(n * in));
  for (long i = 0; i < n; ++i) {
    for (long j = 0; j < in; ++j) xf[static_cast<size_t>(i * in + j)] = static_cast<float>(x(i, j));
  }
  FastResult r;
  r.ld = f.padded_output_dim() + 3;  // a stride wider than the row
  r.y.assign(static_cast<size_t>(n * r.ld), -7.0f);
  std::vector<float> scratch(f.ScratchFloats(n));
  REQUIRE(f.Forward(xf.data(), in, n, r.y.data(), r.ld, scratch.data(), isa));
  return r;
}

Eigen::MatrixXd ToDouble(const FastResult& r, long n, long out) {
  Eigen::MatrixXd y(n, out);
  for (long i = 0; i < n; ++i) {
    for (long j = 0; j < out; ++j) y(i, j) = r.y[static_cast<size_t>(i * r.ld + j)];
  }
  return y;
}

bool SameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

struct IsaGuard {
  IsaGuard() : saved(nn::ActiveKernelIsa()) {}
  ~IsaGuard() { nn::SetActiveKernelIsa(saved); }
  KernelIsa saved;
};

}  // namespace

TEST_CASE("nn kernel: the baseline path is always available", "[nn][kernel]") {
  CHECK(nn::KernelIsaAvailable(KernelIsa::kBaseline));
  CHECK(nn::KernelIsaAvailable(nn::ActiveKernelIsa()));
  CHECK(nn::PaddedColumns(1) == 4);
  CHECK(nn::PaddedColumns(64) == 64);
  CHECK(nn::PaddedColumns(37) == 40);
}

TEST_CASE("nn kernel: every path computes the double network to float accuracy", "[nn][kernel]") {
  const std::vector<std::vector<int>> shapes = {{4, 64, 64, 3},  {3, 16, 2},   {5, 100, 37, 7},
                                                {1, 64, 64, 1},  {13, 17, 9},  {2, 8, 24, 40},
                                                {6, 48, 5, 128}, {4, 1, 1, 4}, {7, 33, 65, 2}};
  uint64_t seed = 1;
  for (const std::vector<int>& sizes : shapes) {
    const Mlp net = RandomNet(sizes, seed++);
    const MlpF32 fast(net);
    REQUIRE(fast.input_dim() == sizes.front());
    REQUIRE(fast.output_dim() == sizes.back());
    for (long n : {1L, 2L, 7L, 13L, 500L}) {
      CAPTURE(sizes, n);
      const Eigen::MatrixXd x = RandomInputs(n, sizes.front(), seed++);
      MlpWorkspace ws;
      const Eigen::MatrixXd ref = net.Forward(x, &ws);
      const Eigen::MatrixXd mag = Magnitudes(net, x);
      // Worst-case float rounding of weights, inputs and each dot product, summed over layers.
      double bound = 0.0;
      for (int s : sizes) bound += (s + 2) * std::numeric_limits<float>::epsilon();
      const FastResult base = RunFast(fast, x, KernelIsa::kBaseline);
      const Eigen::MatrixXd y = ToDouble(base, n, sizes.back());
      const double err = ((y - ref).array().abs() / mag.array().max(1e-30)).maxCoeff();
      CHECK(err <= bound);
      // Padding columns are zero; the stride's gap is untouched.
      for (long i = 0; i < n; ++i) {
        for (long j = sizes.back(); j < base.ld; ++j) {
          const float v = base.y[static_cast<size_t>(i * base.ld + j)];
          CHECK(v == (j < fast.padded_output_dim() ? 0.0f : -7.0f));
        }
      }
      for (KernelIsa isa : kAllIsas) {
        if (!nn::KernelIsaAvailable(isa)) continue;
        CAPTURE(nn::KernelIsaName(isa));
        CHECK(SameBits(RunFast(fast, x, isa).y, base.y));
      }
    }
  }
}

TEST_CASE("nn kernel: a row gives the same bits alone as in a batch", "[nn][kernel]") {
  const Mlp net = RandomNet({4, 64, 64, 3}, 40);
  const MlpF32 fast(net);
  const Eigen::MatrixXd x = RandomInputs(37, 4, 41);
  for (KernelIsa isa : kAllIsas) {
    if (!nn::KernelIsaAvailable(isa)) continue;
    CAPTURE(nn::KernelIsaName(isa));
    const FastResult all = RunFast(fast, x, isa);
    for (long i = 0; i < x.rows(); ++i) {
      const FastResult one = RunFast(fast, x.middleRows(i, 1), isa);
      CHECK(std::memcmp(one.y.data(), all.y.data() + i * all.ld, 3 * sizeof(float)) == 0);
    }
  }
}

TEST_CASE("nn kernel: ReLU keeps NaN", "[nn][kernel]") {
  const Mlp net = RandomNet({3, 16, 16, 2}, 50);
  const MlpF32 fast(net);
  Eigen::MatrixXd x = RandomInputs(9, 3, 51);
  x(4, 1) = std::numeric_limits<double>::quiet_NaN();
  for (KernelIsa isa : kAllIsas) {
    if (!nn::KernelIsaAvailable(isa)) continue;
    CAPTURE(nn::KernelIsaName(isa));
    const Eigen::MatrixXd y = ToDouble(RunFast(fast, x, isa), 9, 2);
    CHECK(y.row(4).array().isNaN().all());
    CHECK(y.topRows(4).allFinite());
    CHECK(y.bottomRows(4).allFinite());
  }
}

TEST_CASE("nn kernel: NnModel evaluates the same bits on every path", "[nn][kernel]") {
  const Mlp net = RandomNet({4, 64, 64, 3}, 60);
  const NnModel model(net, 3, 1, NnFitReport{});
  const Eigen::MatrixXd x = RandomInputs(500, 3, 61), u = RandomInputs(500, 1, 62);
  Eigen::MatrixXd z(500, 4);
  z << x, u;
  MlpWorkspace ws;
  const Eigen::MatrixXd ref = net.Forward(z, &ws);
  const Eigen::MatrixXd mag = Magnitudes(net, z);
  IsaGuard guard;
  REQUIRE(nn::SetActiveKernelIsa(KernelIsa::kBaseline));
  Eigen::MatrixXd base;
  ModelScratch scratch;
  model.Derivative(x, u, 0.0, &base, &scratch);
  CHECK(((base - ref).array().abs() / mag.array()).maxCoeff() < 1e-5);
  for (KernelIsa isa : kAllIsas) {
    if (!nn::SetActiveKernelIsa(isa)) continue;
    CAPTURE(nn::KernelIsaName(isa));
    Eigen::MatrixXd xdot;
    model.Derivative(x, u, 0.0, &xdot, &scratch);
    CHECK(xdot == base);
  }
  // An unavailable path is refused and leaves the active one alone.
  for (KernelIsa isa : kAllIsas) {
    if (nn::KernelIsaAvailable(isa)) continue;
    const KernelIsa before = nn::ActiveKernelIsa();
    CHECK_FALSE(nn::SetActiveKernelIsa(isa));
    CHECK(nn::ActiveKernelIsa() == before);
  }
}

}  // namespace sindyrl
