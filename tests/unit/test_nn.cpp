// The feed-forward network: backpropagation against finite differences, Adam's update rule,
// initialisation, buffer reuse, and a fit of sin on [−π, π].

#include <catch2/catch.hpp>
#include <cmath>

#include "core/random.hpp"
#include "nn/mlp.hpp"

namespace sindyrl {
namespace {

Eigen::MatrixXd RandomMatrix(Eigen::Index rows, Eigen::Index cols, Rng* rng) {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i) {
    for (Eigen::Index j = 0; j < cols; ++j) m(i, j) = rng->Normal();
  }
  return m;
}

double Loss(const Mlp& net, const Eigen::MatrixXd& x, const Eigen::MatrixXd& target) {
  MlpWorkspace ws;
  return MseLoss(net.Forward(x, &ws), target, nullptr);
}

}  // namespace

TEST_CASE("Mlp gradients match central finite differences", "[nn]") {
  const Activation activation = GENERATE(Activation::kRelu, Activation::kTanh);
  CAPTURE(ActivationName(activation));
  Rng rng(7);
  Mlp net({3, 5, 4, 2}, WeightInit::kHeUniform, &rng, activation);
  for (DenseLayer& layer : *net.mutable_layers()) layer.b = RandomMatrix(1, layer.b.size(), &rng);
  const Eigen::MatrixXd x = RandomMatrix(6, 3, &rng);
  const Eigen::MatrixXd target = RandomMatrix(6, 2, &rng);

  MlpWorkspace ws;
  Eigen::MatrixXd dy, dx;
  MlpParameters grads;
  MseLoss(net.Forward(x, &ws), target, &dy);
  net.Backward(x, dy, &ws, &grads, &dx);

  const double h = 1e-6;
  double worst = 0.0;
  for (int l = 0; l < net.num_layers(); ++l) {
    for (int part = 0; part < 2; ++part) {
      const Eigen::Index size = part == 0 ? net.layers()[l].w.size() : net.layers()[l].b.size();
      for (Eigen::Index k = 0; k < size; ++k) {
        Mlp plus = net, minus = net;
        double& p = part == 0 ? (*plus.mutable_layers())[l].w.data()[k]
                              : (*plus.mutable_layers())[l].b.data()[k];
        double& m = part == 0 ? (*minus.mutable_layers())[l].w.data()[k]
                              : (*minus.mutable_layers())[l].b.data()[k];
        p += h;
        m -= h;
        const double fd = (Loss(plus, x, target) - Loss(minus, x, target)) / (2 * h);
        const double an = part == 0 ? grads[l].w.data()[k] : grads[l].b.data()[k];
        CAPTURE(l, part, k, fd, an);
        REQUIRE(std::abs(fd - an) < 1e-7);
        worst = std::max(worst, std::abs(fd - an));
      }
    }
  }
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    Eigen::MatrixXd xp = x, xm = x;
    xp.data()[k] += h;
    xm.data()[k] -= h;
    const double fd = (Loss(net, xp, target) - Loss(net, xm, target)) / (2 * h);
    CAPTURE(k);
    REQUIRE(std::abs(fd - dx.data()[k]) < 1e-7);
  }
  // The gradient is not trivially zero (a dead network would pass the checks above).
  double norm = 0.0;
  for (const DenseLayer& g : grads) norm += g.w.squaredNorm();
  CHECK(norm > 1e-3);
}

TEST_CASE("A tanh Mlp computes tanh layers, and its input Jacobian is exact", "[nn]") {
  Rng rng(11);
  const Mlp net({2, 3, 1}, WeightInit::kXavierUniform, &rng, Activation::kTanh);
  REQUIRE(net.activation() == Activation::kTanh);
  const Eigen::MatrixXd x = RandomMatrix(4, 2, &rng);
  MlpWorkspace ws;
  const Eigen::MatrixXd y = net.Forward(x, &ws);
  const MlpParameters& p = net.layers();
  const Eigen::MatrixXd hidden = ((x * p[0].w).rowwise() + p[0].b).array().tanh().matrix();
  const Eigen::MatrixXd expected = (hidden * p[1].w).rowwise() + p[1].b;
  CHECK((y - expected).cwiseAbs().maxCoeff() < 1e-15);

  const Eigen::VectorXd x0 = x.row(0).transpose();
  const Eigen::MatrixXd jac = net.InputJacobian(x0);
  const double h = 1e-6;
  for (int k = 0; k < 2; ++k) {
    Eigen::MatrixXd xp = x0.transpose(), xm = x0.transpose();
    xp(0, k) += h;
    xm(0, k) -= h;
    MlpWorkspace wp, wm;
    const double fd = (net.Forward(xp, &wp)(0, 0) - net.Forward(xm, &wm)(0, 0)) / (2 * h);
    CHECK(std::abs(jac(0, k) - fd) < 1e-8);
  }
  CHECK(ParseActivation("tanh") == Activation::kTanh);
  CHECK(ParseActivation("relu") == Activation::kRelu);
  CHECK_FALSE(ParseActivation("sigmoid"));
  CHECK(Mlp({2, 3, 1}, WeightInit::kXavierUniform, &rng).activation() == Activation::kRelu);
}

TEST_CASE("Mlp forward of a batch equals row by row and reuses its buffers", "[nn]") {
  Rng rng(3);
  const Mlp net({4, 16, 16, 3}, WeightInit::kHeNormal, &rng);
  const Eigen::MatrixXd x = RandomMatrix(10, 4, &rng);
  MlpWorkspace ws;
  const Eigen::MatrixXd batch = net.Forward(x, &ws);
  REQUIRE(batch.rows() == 10);
  REQUIRE(batch.cols() == 3);
  const double* data = ws.a.back().data();
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    const Eigen::MatrixXd row = net.Forward(x.row(i), &ws);
    CHECK((row - batch.row(i)).cwiseAbs().maxCoeff() < 1e-14);
  }
  CHECK(ws.a.back().data() == data);  // smaller batches use the top rows, no reallocation
  // Hand-computed: one layer's output is relu(x·W + b) then linear.
  const auto& L = net.layers();
  const Eigen::MatrixXd h1 = ((x * L[0].w).rowwise() + L[0].b).cwiseMax(0.0);
  const Eigen::MatrixXd h2 = ((h1 * L[1].w).rowwise() + L[1].b).cwiseMax(0.0);
  const Eigen::MatrixXd y = (h2 * L[2].w).rowwise() + L[2].b;
  CHECK((y - batch).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("Adam's first step moves every parameter by lr against its gradient's sign", "[nn]") {
  Rng rng(5);
  Mlp net({2, 3, 1}, WeightInit::kXavierUniform, &rng);
  const Mlp before = net;
  MlpParameters grads = net.layers();
  for (DenseLayer& g : grads) {
    g.w = RandomMatrix(g.w.rows(), g.w.cols(), &rng);
    g.b = RandomMatrix(1, g.b.size(), &rng);
  }
  AdamOptions o;
  o.lr = 0.01;
  Adam adam(net, o);
  adam.Step(grads, &net);
  CHECK(adam.steps() == 1);
  for (size_t l = 0; l < grads.size(); ++l) {
    // m̂ = g, v̂ = g², so the step is lr·g/(|g| + ε).
    const Eigen::MatrixXd expect =
        before.layers()[l].w.array() -
        o.lr * grads[l].w.array() / (grads[l].w.array().abs() + o.epsilon);
    CHECK((net.layers()[l].w - expect).cwiseAbs().maxCoeff() < 1e-15);
  }
  // Second step with the same gradient: m̂ and v̂ are again g and g² after bias correction.
  const Mlp mid = net;
  adam.Step(grads, &net);
  const Eigen::MatrixXd expect = mid.layers()[0].w.array() -
                                 o.lr * grads[0].w.array() / (grads[0].w.array().abs() + o.epsilon);
  CHECK((net.layers()[0].w - expect).cwiseAbs().maxCoeff() < 1e-14);
}

TEST_CASE("Weight initialisations have their documented ranges and names", "[nn]") {
  Rng rng(11);
  const Mlp he({200, 100}, WeightInit::kHeUniform, &rng);
  const double bound = std::sqrt(6.0 / 200);
  CHECK(he.layers()[0].w.cwiseAbs().maxCoeff() <= bound);
  const double var = he.layers()[0].w.squaredNorm() / static_cast<double>(he.layers()[0].w.size());
  CHECK(var == Approx(2.0 / 200).epsilon(0.05));
  CHECK(he.layers()[0].b.isZero());
  const Mlp lecun({50, 10}, WeightInit::kLecunUniform, &rng);
  CHECK(lecun.layers()[0].w.cwiseAbs().maxCoeff() <= 1.0 / std::sqrt(50.0));
  CHECK(he.num_parameters() == 200 * 100 + 100);
  for (WeightInit w : {WeightInit::kHeUniform, WeightInit::kHeNormal, WeightInit::kXavierUniform,
                       WeightInit::kLecunUniform}) {
    CHECK(ParseWeightInit(WeightInitName(w)) == w);
  }
  CHECK_FALSE(ParseWeightInit("glorot").has_value());
}

TEST_CASE("Mlp fits sin on -pi to pi", "[nn]") {
  Rng rng(1);
  Mlp net({1, 64, 64, 1}, WeightInit::kHeUniform, &rng);
  const int n = 256;
  const Eigen::MatrixXd x = Eigen::VectorXd::LinSpaced(n, -M_PI, M_PI);
  const Eigen::MatrixXd y = x.array().sin().matrix();
  Adam adam(net, AdamOptions{});
  MlpWorkspace ws;
  MlpParameters grads;
  Eigen::MatrixXd dy, xb(32, 1), yb(32, 1);
  for (int step = 0; step < 3000; ++step) {
    for (int i = 0; i < 32; ++i) {
      const auto k = static_cast<Eigen::Index>(rng.NextU64() % n);
      xb(i, 0) = x(k, 0);
      yb(i, 0) = y(k, 0);
    }
    MseLoss(net.Forward(xb, &ws), yb, &dy);
    net.Backward(xb, dy, &ws, &grads);
    adam.Step(grads, &net);
  }
  // Held-out points between the training grid's.
  const Eigen::MatrixXd xt = Eigen::VectorXd::LinSpaced(101, -M_PI + 0.01, M_PI - 0.01);
  const Eigen::MatrixXd err = net.Forward(xt, &ws) - Eigen::MatrixXd(xt.array().sin());
  const double rmse = std::sqrt(err.squaredNorm() / 101);
  CAPTURE(rmse, err.cwiseAbs().maxCoeff());
  CHECK(rmse < 0.02);
  CHECK(err.cwiseAbs().maxCoeff() < 0.06);
}

}  // namespace sindyrl
