// model.kind "nn": the trainer and its immutable snapshots.

#include <catch2/catch.hpp>
#include <cmath>

#include "core/error.hpp"
#include "core/random.hpp"
#include "model/nn_model.hpp"
#include "test_util.hpp"

namespace sindyrl {
namespace {

// ṗ = v, v̇ = −ω²p − 0.3v + u at random states and actions.
struct Data {
  Eigen::MatrixXd x, u, xdot;
};

Data Oscillator(int n, uint64_t seed, double omega2 = 2.0) {
  Rng rng(seed);
  Data d{Eigen::MatrixXd(n, 2), Eigen::MatrixXd(n, 1), Eigen::MatrixXd(n, 2)};
  for (int i = 0; i < n; ++i) {
    d.x(i, 0) = rng.Uniform(-2, 2);
    d.x(i, 1) = rng.Uniform(-2, 2);
    d.u(i, 0) = rng.Uniform(-4, 4);
    d.xdot(i, 0) = d.x(i, 1);
    d.xdot(i, 1) = -omega2 * d.x(i, 0) - 0.3 * d.x(i, 1) + d.u(i, 0);
  }
  return d;
}

Eigen::MatrixXd Predict(const DynamicsModel& m, const Data& d) {
  Eigen::MatrixXd xdot;
  ModelScratch scratch;
  m.Derivative(d.x, d.u, 0.0, &xdot, &scratch);
  return xdot;
}

// The double network itself (what the trainer's exactness claims are about).
Eigen::MatrixXd PredictDouble(const NnModel& m, const Data& d) {
  Eigen::MatrixXd z(d.x.rows(), d.x.cols() + d.u.cols());
  z << d.x, d.u;
  MlpWorkspace ws;
  return m.network().Forward(z, &ws);
}

double R2(const Eigen::VectorXd& pred, const Eigen::VectorXd& truth) {
  return 1.0 - (pred - truth).squaredNorm() / (truth.array() - truth.mean()).square().sum();
}

}  // namespace

TEST_CASE("nn model predicts the oscillator's derivative on held-out data", "[nn]") {
  NnTrainer trainer(2, 1, NnOptions{});
  const Data train = Oscillator(400, 1), test = Oscillator(200, 2);
  const auto model = trainer.Fit(train.x, train.u, train.xdot);
  const Eigen::MatrixXd pred = Predict(*model, test);
  for (int j = 0; j < 2; ++j) {
    CAPTURE(j, model->report().loss);
    CHECK(R2(pred.col(j), test.xdot.col(j)) > 0.99);
  }
  const NnFitReport& r = model->report();
  CHECK(model->kind() == "nn");
  CHECK(r.architecture == "3-64-64-2 relu, linear output");
  CHECK(r.layers == std::vector<int>{3, 64, 64, 2});
  CHECK(r.parameters == (3 * 64 + 64) + (64 * 64 + 64) + (64 * 2 + 2));
  CHECK(r.samples == 400);
  CHECK(r.steps == NnOptions{}.first_steps);
  CHECK(r.fit_index == 1);
  CHECK(r.loss < 0.01 * r.initial_loss);
  REQUIRE(r.rmse.size() == 2);
  CHECK(r.rmse(1) <
        0.1 * std::sqrt((train.xdot.col(1).array() - train.xdot.col(1).mean()).square().mean()));
}

TEST_CASE("nn refits continue from the current weights and leave old snapshots alone", "[nn]") {
  NnOptions o;
  o.first_steps = 1500;
  o.steps = 300;
  NnTrainer trainer(2, 1, o);
  const Data before = Oscillator(400, 3, 2.0);
  const auto m1 = trainer.Fit(before.x, before.u, before.xdot);
  const Data probe = Oscillator(50, 4, 2.0);
  const Eigen::MatrixXd p1 = Predict(*m1, probe);

  // The system changes (ω² 2 → 4): the old weights start off, a short continued fit adapts.
  const Data after = Oscillator(400, 5, 4.0);
  const auto m2 = trainer.Fit(after.x, after.u, after.xdot);
  const NnFitReport& r = m2->report();
  CHECK(r.fit_index == 2);
  CHECK(r.steps == 300);
  CHECK(r.total_steps == 1800);
  CAPTURE(r.initial_loss, r.loss, m1->report().loss);
  CHECK(r.loss < 0.2 * r.initial_loss);
  const Data probe_after = Oscillator(200, 6, 4.0);
  CHECK(R2(Predict(*m2, probe_after).col(1), probe_after.xdot.col(1)) > 0.98);

  CHECK(Predict(*m1, probe) == p1);  // the published snapshot did not change
}

TEST_CASE("nn refits re-standardise without changing the function", "[nn]") {
  NnOptions o;
  o.first_steps = 200;
  o.steps = 0;  // no training: only the window's statistics change
  NnTrainer trainer(2, 1, o);
  Data a = Oscillator(300, 7);
  const auto m1 = trainer.Fit(a.x, a.u, a.xdot);
  Data b = Oscillator(300, 8);
  b.x = (b.x.array() * 3.0 + 1.5).matrix();  // other means and spreads
  b.u *= 0.25;
  b.xdot = (b.xdot.array() * 5.0 - 2.0).matrix();
  const auto m2 = trainer.Fit(b.x, b.u, b.xdot);
  const Data probe = Oscillator(100, 9);
  CHECK(test::MaxScaledDiff(PredictDouble(*m2, probe), PredictDouble(*m1, probe)) < 1e-10);
  CHECK(m2->report().steps == 0);
}

TEST_CASE("nn fits are deterministic for a seed", "[nn]") {
  NnOptions o;
  o.first_steps = 300;
  const Data d = Oscillator(200, 10), probe = Oscillator(20, 11);
  NnTrainer a(2, 1, o), b(2, 1, o);
  const Eigen::MatrixXd pa = Predict(*a.Fit(d.x, d.u, d.xdot), probe);
  CHECK(Predict(*b.Fit(d.x, d.u, d.xdot), probe) == pa);  // bit for bit
  o.seed = 2;
  NnTrainer c(2, 1, o);
  CHECK((Predict(*c.Fit(d.x, d.u, d.xdot), probe) - pa).cwiseAbs().maxCoeff() > 1e-6);
}

TEST_CASE("nn fits a transition window by forward differences", "[nn]") {
  NnOptions o;
  o.first_steps = 100;
  const Data d = Oscillator(100, 12);
  TransitionBatch w;
  w.x = d.x;
  w.u = d.u;
  w.x_next = d.x + 0.05 * d.xdot;
  w.t = Eigen::VectorXd::Zero(100);
  NnTrainer a(2, 1, o), b(2, 1, o);
  const Data probe = Oscillator(20, 13);
  CHECK(test::MaxScaledDiff(PredictDouble(*a.Fit(w, 0.05), probe),
                            PredictDouble(*b.Fit(d.x, d.u, d.xdot), probe)) < 1e-9);
}

TEST_CASE("nn model evaluates a population in chunks without reallocating", "[nn]") {
  NnOptions o;
  o.first_steps = 50;
  NnTrainer trainer(2, 1, o);
  const Data d = Oscillator(100, 14);
  const auto model = trainer.Fit(d.x, d.u, d.xdot);
  const Data pop = Oscillator(1000, 15);  // several chunks, the last one partial
  Eigen::MatrixXd xdot;
  ModelScratch scratch;
  model->Derivative(pop.x, pop.u, 0.0, &xdot, &scratch);
  REQUIRE(xdot.rows() == 1000);
  REQUIRE(xdot.cols() == 2);
  std::vector<const double*> data;
  for (const auto& m : scratch.buffers) data.push_back(m.data());
  const double* out = xdot.data();
  Eigen::MatrixXd again;
  for (int rep = 0; rep < 3; ++rep) model->Derivative(pop.x, pop.u, 1.0, &xdot, &scratch);
  for (size_t i = 0; i < data.size(); ++i) CHECK(scratch.buffers[i].data() == data[i]);
  CHECK(xdot.data() == out);
  // Row by row (each a batch of one) gives the same bits.
  ModelScratch one;
  for (Eigen::Index i = 0; i < 1000; i += 37) {
    Eigen::MatrixXd xi = pop.x.row(i), ui = pop.u.row(i), yi;
    model->Derivative(xi, ui, 0.0, &yi, &one);
    CHECK(yi == xdot.row(i));
  }
  // And a hand evaluation of the published (double) network, to float accuracy: the planner
  // evaluates a float32 copy (tests/unit/test_nn_kernel.cpp bounds its rounding).
  const auto& L = model->network().layers();
  Eigen::MatrixXd z(1, 3);
  z << pop.x.row(5), pop.u.row(5);
  const Eigen::MatrixXd h1 = ((z * L[0].w) + L[0].b).cwiseMax(0.0);
  const Eigen::MatrixXd h2 = ((h1 * L[1].w) + L[1].b).cwiseMax(0.0);
  const Eigen::MatrixXd hand = h2 * L[2].w + L[2].b;
  CHECK(test::MaxScaledDiff(xdot.row(5), hand) < 1e-5);
  CHECK(test::MaxScaledDiff(xdot.row(5), hand) > 0.0);  // it is the float path
}

TEST_CASE("nn options and inputs are validated with the field named", "[nn]") {
  CHECK_FALSE(NnOptions{}.Validate());
  auto message = [](auto edit) {
    NnOptions o;
    edit(&o);
    const Issue issue = o.Validate();
    return issue ? issue->Sentence() : std::string();
  };
  CHECK(message([](NnOptions* o) { o->hidden.clear(); }).starts_with("hidden "));
  CHECK(message([](NnOptions* o) { o->hidden = {64, 0}; }).starts_with("hidden[1] "));
  CHECK(message([](NnOptions* o) { o->lr = 0; }).starts_with("lr "));
  CHECK(message([](NnOptions* o) { o->lr = NAN; }).starts_with("lr "));
  CHECK(message([](NnOptions* o) { o->batch_size = 0; }).starts_with("batch_size "));
  CHECK(message([](NnOptions* o) { o->steps = -1; }).starts_with("steps "));
  CHECK(message([](NnOptions* o) { o->first_steps = 0; }).starts_with("first_steps "));

  NnOptions bad;
  bad.batch_size = -3;
  CHECK(test::InvalidMessage([&] { NnTrainer t(2, 1, bad); }).starts_with("batch_size"));

  NnOptions o;
  o.first_steps = 10;
  NnTrainer trainer(2, 1, o);
  const Data d = Oscillator(10, 16);
  CHECK_FALSE(test::InvalidMessage([&] { trainer.Fit(d.x, d.u, d.xdot.leftCols(1)); }).empty());
  Data nan = d;
  nan.u(3, 0) = NAN;
  CHECK(test::InvalidMessage([&] { trainer.Fit(nan.x, nan.u, nan.xdot); }).find("finite") !=
        std::string::npos);
  try {
    trainer.Fit(d.x.topRows(1), d.u.topRows(1), d.xdot.topRows(1));
    FAIL("a one-row window was accepted");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kNotReady);
  }
  CHECK(trainer.fits() == 0);  // failed fits change nothing
  const auto m = trainer.Fit(d.x, d.u, d.xdot);
  Eigen::MatrixXd xdot;
  ModelScratch s;
  CHECK_FALSE(test::InvalidMessage([&] { m->Derivative(d.x, d.x, 0.0, &xdot, &s); }).empty());
}

}  // namespace sindyrl
