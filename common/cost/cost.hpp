#pragma once
// The stage cost ℓ(x, u, t) = Σ terms, each with a weight:
//   state:            w·(x_i − target)²
//   state, reference: w·(x_i − r(t))², r(t) = offset + amplitude·sin(2π·t/period + phase)
//   angle:            w·wrap(atan2(x_sin, x_cos) − target)², wrap to (−π, π]
//   action:           w·u_j²

#include <Eigen/Dense>
#include <vector>

namespace sindyrl {

struct SineReference {
  double amplitude = 1.0;
  double period = 1.0;
  double phase = 0.0;
  double offset = 0.0;
  double operator()(double t) const;
  double Rate(double t) const;  // dr/dt
};

struct CostTerm {
  enum class Kind { kState, kStateReference, kAngle, kAction };
  Kind kind = Kind::kState;
  int index = 0;      // state index (state, reference, angle: the cos component) or action index
  int sin_index = 0;  // angle only
  double target = 0.0;
  SineReference reference;
  double weight = 1.0;
};

// Wraps an angle to (−π, π].
double WrapAngle(double a);

// ℓ and its derivatives at one point. Every term is w·r² of a residual r(x, u, t); the Hessian
// is Gauss–Newton's, Σ 2w·∇r·∇rᵀ (exact for the quadratic terms; for an angle term it leaves
// out 2w·r·∇²r, which vanishes on target, and it is positive semidefinite everywhere).
struct CostDerivatives {
  double value = 0.0;
  Eigen::VectorXd lx, lu;         // ∂ℓ/∂x (nx), ∂ℓ/∂u (nu)
  Eigen::MatrixXd lxx, luu, lux;  // nx × nx, nu × nu, nu × nx (zero: no term couples x and u)
};

class Cost {
 public:
  Cost() = default;
  explicit Cost(std::vector<CostTerm> terms) : terms_(std::move(terms)) {}
  const std::vector<CostTerm>& terms() const { return terms_; }

  // cost(i) += ℓ(row i of x, row i of u, t) for every row.
  void Accumulate(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                  Eigen::VectorXd* cost) const;
  double Evaluate(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t) const;
  // Gradient and Gauss–Newton Hessian at (x, u, t). The angle's residual wrap(atan2(s, c) − θ*)
  // has ∇ = (−s, c)/(c² + s²) in (c, s), taken as 0 at c = s = 0 (where atan2 reads 0) and
  // one-sided at the wrap's jump (residual ±π).
  void Derivatives(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t,
                   CostDerivatives* out) const;

 private:
  std::vector<CostTerm> terms_;
};

}  // namespace sindyrl
