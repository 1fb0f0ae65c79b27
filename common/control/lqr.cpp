#include "control/lqr.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <vector>

namespace sindyrl {
namespace {

constexpr double kSymmetry = 1e-10;
constexpr double kDefinite = 1e-12;

double MaxNorm(const Eigen::MatrixXd& m) { return m.size() ? m.cwiseAbs().maxCoeff() : 0.0; }

std::string Num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

[[noreturn]] void NoSolution(const std::string& reason) {
  throw Error(ErrorCode::kNoSolution, "no stabilizing LQR solution at this point: " + reason);
}

}  // namespace

Issue CheckWeightMatrix(const Eigen::MatrixXd& m, const std::string& field, bool definite) {
  const double scale = MaxNorm(m);
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = i + 1; j < m.cols(); ++j) {
      if (std::abs(m(i, j) - m(j, i)) > kSymmetry * scale) {
        const auto at = [&](Eigen::Index r, Eigen::Index c) {
          return field + "[" + std::to_string(r) + "][" + std::to_string(c) + "] = " + Num(m(r, c));
        };
        return FieldIssue{field, "is not symmetric: " + at(i, j) + " but " + at(j, i), false};
      }
    }
  }
  // Eigenvalues of the matrix scaled to max norm 1, so that entries near the double range
  // cannot overflow inside the solver; reported in the matrix's own units.
  Eigen::VectorXd l = Eigen::VectorXd::Zero(m.rows());  // ascending
  if (scale > 0) {
    const Eigen::MatrixXd unit = m / scale;
    const Eigen::MatrixXd sym = 0.5 * (unit + unit.transpose());
    l = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(sym, Eigen::EigenvaluesOnly).eigenvalues();
  }
  const double big = l.size() ? l.cwiseAbs().maxCoeff() : 0.0;
  if (definite && !(l.size() > 0 && l(0) > kDefinite * big)) {
    return FieldIssue{field,
                      "must be positive definite; its smallest eigenvalue is " +
                          Num(l.size() ? l(0) * scale : 0.0),
                      false};
  }
  if (!definite && l.size() > 0 && l(0) < -kDefinite * big) {
    return FieldIssue{
        field, "must be positive semidefinite; its smallest eigenvalue is " + Num(l(0) * scale),
        false};
  }
  return std::nullopt;
}

namespace {

// The doubling from H = Q (symmetric) and the checks of its answer; the closed loop's stability
// is left to the caller.
LqrResult Solve(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXd& qs,
                const Eigen::MatrixXd& rs, const Eigen::LLT<Eigen::MatrixXd>& r_llt,
                const LqrOptions& options) {
  const Eigen::Index n = a.rows();
  const Eigen::MatrixXd eye = Eigen::MatrixXd::Identity(n, n);
  // Structured doubling: A_{k+1} = A_k·W⁻¹·A_k, G_{k+1} = G_k + A_k·W⁻¹·G_k·A_kᵀ,
  // H_{k+1} = H_k + A_kᵀ·H_k·W⁻¹·A_k with W = I + G_k·H_k; H_k → P.
  Eigen::MatrixXd ak = a, g = b * r_llt.solve(b.transpose()), h = qs;
  g = 0.5 * (g + g.transpose());
  const double bound = options.max_growth * std::max({1.0, MaxNorm(qs), MaxNorm(rs)});
  LqrResult out;
  bool converged = false;
  for (int k = 0; k < options.max_doublings && !converged; ++k) {
    // W = I + G·H has eigenvalues ≥ 1 (G, H PSD), so the LU never meets a singular matrix.
    const Eigen::PartialPivLU<Eigen::MatrixXd> w(eye + g * h);
    const Eigen::MatrixXd w_a = w.solve(ak);
    const Eigen::MatrixXd w_g = w.solve(g);
    Eigen::MatrixXd h_next = h + ak.transpose() * h * w_a;
    g = g + ak * w_g * ak.transpose();
    ak = ak * w_a;
    h_next = 0.5 * (h_next + h_next.transpose());
    g = 0.5 * (g + g.transpose());
    out.doublings = k + 1;
    if (!h_next.allFinite() || !g.allFinite() || !ak.allFinite()) {
      NoSolution("the doubling overflowed after " + std::to_string(k + 1) +
                 " doublings: the linearization or the weights are too large, or it has an "
                 "unstable mode the actions cannot stabilize");
    }
    if (MaxNorm(h_next) > bound) {
      NoSolution("the Riccati solution grows without bound (past " + Num(bound) + " after " +
                 std::to_string(k + 1) +
                 " doublings): the linearization has an unstable mode the actions cannot "
                 "stabilize");
    }
    converged = MaxNorm(h_next - h) <= options.tolerance * MaxNorm(h_next);
    h = std::move(h_next);
  }
  if (!converged) {
    NoSolution("the Riccati doubling did not converge in " + std::to_string(options.max_doublings) +
               " doublings: the linearization has a mode on the unit circle the actions cannot "
               "reach");
  }
  out.p = h;
  const Eigen::MatrixXd s = rs + b.transpose() * out.p * b;
  const Eigen::LLT<Eigen::MatrixXd> s_llt(s);
  if (s_llt.info() != Eigen::Success) NoSolution("R + BᵀPB is not positive definite");
  out.k = s_llt.solve(b.transpose() * out.p * a);
  if (!out.k.allFinite()) NoSolution("the gain K is not finite (the weights overflow)");
  const Eigen::MatrixXd pa = out.p * a;
  const Eigen::MatrixXd residual =
      qs + a.transpose() * pa - a.transpose() * out.p * b * out.k - out.p;
  out.residual = MaxNorm(residual) / std::max(1.0, MaxNorm(out.p));
  if (!(out.residual <= options.max_residual)) {
    NoSolution("the Riccati equation's residual is " + Num(out.residual) +
               " of ‖P‖ (ill-conditioned: the linearization is nearly unstabilizable)");
  }
  const Eigen::EigenSolver<Eigen::MatrixXd> eig(a - b * out.k, false);
  if (eig.info() != Eigen::Success) NoSolution("the closed loop's eigenvalues did not converge");
  std::vector<std::complex<double>> l(eig.eigenvalues().data(),
                                      eig.eigenvalues().data() + eig.eigenvalues().size());
  std::sort(l.begin(), l.end(), [](const std::complex<double>& x, const std::complex<double>& y) {
    const double ax = std::abs(x), ay = std::abs(y);
    if (ax != ay) return ax > ay;
    if (x.real() != y.real()) return x.real() > y.real();
    return x.imag() > y.imag();
  });
  out.closed_loop_eigenvalues =
      Eigen::Map<Eigen::VectorXcd>(l.data(), static_cast<Eigen::Index>(l.size()));
  out.spectral_radius = l.empty() ? 0.0 : std::abs(l.front());
  return out;
}

}  // namespace

LqrResult SolveDiscreteLqr(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                           const Eigen::MatrixXd& q, const Eigen::MatrixXd& r,
                           const LqrOptions& options) {
  const Eigen::Index n = a.rows(), m = b.cols();
  if (a.cols() != n || b.rows() != n || q.rows() != n || q.cols() != n || r.rows() != m ||
      r.cols() != m || m == 0) {
    throw Error(ErrorCode::kInternal, "SolveDiscreteLqr: the matrices' shapes do not fit");
  }
  if (!a.allFinite() || !b.allFinite()) NoSolution("the linearization is not finite");
  const Eigen::MatrixXd qs = 0.5 * (q + q.transpose());
  const Eigen::MatrixXd rs = 0.5 * (r + r.transpose());
  const Eigen::LLT<Eigen::MatrixXd> r_llt(rs);
  if (r_llt.info() != Eigen::Success) {
    ThrowInvalid("R is not positive definite (its Cholesky factorization fails)");
  }
  const auto stable = [&](const LqrResult& x) {
    return x.spectral_radius < 1.0 - options.stable_margin;
  };
  const LqrResult out = Solve(a, b, qs, rs, r_llt, options);
  if (stable(out)) return out;
  // An unstable mode Q does not weight: the doubling from H = Q stays on a solution that does
  // not stabilize (Q = 0 on the mode keeps P = 0 there), though a stabilizing one exists when the
  // actions reach the mode. That solution is continuous in Q, so a slightly definite Q finds it.
  if (Eigen::LLT<Eigen::MatrixXd>(qs).info() != Eigen::Success || qs.diagonal().minCoeff() <= 0.0) {
    const double eps = 1e-10 * std::max({1.0, MaxNorm(qs), MaxNorm(rs)});
    try {
      const LqrResult nudged =
          Solve(a, b, qs + eps * Eigen::MatrixXd::Identity(n, n), rs, r_llt, options);
      if (stable(nudged)) return nudged;
    } catch (const Error&) {
      // Not reachable either: the refusal below names the first answer's closed loop.
    }
  }
  NoSolution("the closed loop A_d − B_d·K has spectral radius " + Num(out.spectral_radius) +
             " ≥ 1: the linearization has an unstable mode that the actions cannot stabilize");
}

}  // namespace sindyrl
