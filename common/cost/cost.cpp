#include "cost/cost.hpp"

#include <cmath>

namespace sindyrl {

double SineReference::operator()(double t) const {
  return offset + amplitude * std::sin(2.0 * M_PI * t / period + phase);
}

double SineReference::Rate(double t) const {
  return amplitude * (2.0 * M_PI / period) * std::cos(2.0 * M_PI * t / period + phase);
}

namespace {

// std::remainder(a, 2π) without the libm call for |a| ≤ 2·2π (the cost's range: an atan2
// minus a target), same bits: with P = 2π and H = P/2 (both exact), |a| ≤ H has quotient
// n = 0 (a tie rounds to the even 0); for H < |a| ≤ 2P, a ∓ P is exact (Sterbenz) and n = ±1
// while it stays inside (−H, H). Everything else, ties included, goes to libm.
// (Checked bit for bit against std::remainder in tests/unit/test_fast_paths.cpp.)
double Remainder2Pi(double a) {
  constexpr double kP = 2.0 * M_PI, kH = M_PI;
  if (std::abs(a) <= kH) return a;
  if (a > kH && a <= 2.0 * kP) {
    const double r = a - kP;
    if (r < kH) return r;
  } else if (a < -kH && a >= -2.0 * kP) {
    const double r = a + kP;
    if (r > -kH) return r == 0.0 ? -0.0 : r;  // a zero remainder keeps the sign of a
  }
  return std::remainder(a, kP);
}

}  // namespace

double WrapAngle(double a) {
  // (−π, π]: remainder gives [−π, π]; map −π to π.
  double w = Remainder2Pi(a);
  if (w <= -M_PI) w += 2.0 * M_PI;
  return w;
}

void Cost::Accumulate(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                      Eigen::VectorXd* cost) const {
  for (const CostTerm& term : terms_) {
    switch (term.kind) {
      case CostTerm::Kind::kState:
        *cost += term.weight * (x.col(term.index).array() - term.target).square().matrix();
        break;
      case CostTerm::Kind::kStateReference: {
        const double r = term.reference(t);
        *cost += term.weight * (x.col(term.index).array() - r).square().matrix();
        break;
      }
      case CostTerm::Kind::kAngle:
        for (Eigen::Index i = 0; i < x.rows(); ++i) {
          const double e =
              WrapAngle(std::atan2(x(i, term.sin_index), x(i, term.index)) - term.target);
          (*cost)(i) += term.weight * e * e;
        }
        break;
      case CostTerm::Kind::kAction:
        *cost += term.weight * u.col(term.index).array().square().matrix();
        break;
    }
  }
}

double Cost::Evaluate(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t) const {
  Eigen::VectorXd c = Eigen::VectorXd::Zero(1);
  Accumulate(Eigen::MatrixXd(x.transpose()), Eigen::MatrixXd(u.transpose()), t, &c);
  return c(0);
}

void Cost::Derivatives(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t,
                       CostDerivatives* out) const {
  const Eigen::Index nx = x.size(), nu = u.size();
  out->value = Evaluate(x, u, t);
  out->lx.setZero(nx);
  out->lu.setZero(nu);
  out->lxx.setZero(nx, nx);
  out->luu.setZero(nu, nu);
  out->lux.setZero(nu, nx);
  for (const CostTerm& term : terms_) {
    const double w2 = 2.0 * term.weight;
    switch (term.kind) {
      case CostTerm::Kind::kState:
      case CostTerm::Kind::kStateReference: {
        const double r = term.kind == CostTerm::Kind::kState ? term.target : term.reference(t);
        out->lx(term.index) += w2 * (x(term.index) - r);
        out->lxx(term.index, term.index) += w2;
        break;
      }
      case CostTerm::Kind::kAngle: {
        const double c = x(term.index), s = x(term.sin_index);
        const double e = WrapAngle(std::atan2(s, c) - term.target);
        const double rho = std::hypot(c, s);  // c² + s² could under- or overflow
        if (!(rho > 0.0)) break;
        const double dc = -(s / rho) / rho, ds = (c / rho) / rho;  // ∇θ
        out->lx(term.index) += w2 * e * dc;
        out->lx(term.sin_index) += w2 * e * ds;
        out->lxx(term.index, term.index) += w2 * dc * dc;
        out->lxx(term.index, term.sin_index) += w2 * dc * ds;
        out->lxx(term.sin_index, term.index) += w2 * ds * dc;
        out->lxx(term.sin_index, term.sin_index) += w2 * ds * ds;
        break;
      }
      case CostTerm::Kind::kAction:
        out->lu(term.index) += w2 * u(term.index);
        out->luu(term.index, term.index) += w2;
        break;
    }
  }
}

}  // namespace sindyrl
