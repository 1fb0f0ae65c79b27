#pragma once
// A dynamics model evaluated for a whole batch at once: continuous, ẋ = f(x, u, t) (rolled out
// by the planner's integrator), or discrete, x_{k+1} = f(x_k, u_k, t_k) (the rollout iterates the
// map). Models are immutable once built (shared as std::shared_ptr<const DynamicsModel>);
// per-call scratch memory belongs to the caller, so one model serves many concurrent planners.
//
// An ensemble is a model with members: Derivative is its aggregate (what a planner without
// uncertainty plans with), member(m) the m-th member, all on the same states and actions.

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

namespace sindyrl {

struct KernelForm;  // model/kernel_form.hpp

// Caller-owned scratch buffers a model may resize and reuse between calls.
struct ModelScratch {
  std::vector<Eigen::MatrixXd> buffers;
};

enum class ModelTime { kContinuous, kDiscrete };

class DynamicsModel {
 public:
  virtual ~DynamicsModel() = default;
  virtual std::string kind() const = 0;
  virtual int state_dim() const = 0;
  virtual int action_dim() const = 0;
  // Row i of xdot = f(row i of x, row i of u, t). x: n × nx, u: n × nu; xdot resized n × nx.
  // For a discrete model f is the next state.
  virtual void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                          Eigen::MatrixXd* xdot, ModelScratch* scratch) const = 0;
  virtual ModelTime time() const { return ModelTime::kContinuous; }
  // ∂f/∂x (a: nx × nx) and ∂f/∂u (b: nx × nu) at one point, exact (not differenced), of the
  // function Derivative evaluates (for a discrete model, of the map). For an ensemble, of the
  // aggregate; member(m).Jacobian for a member. The default throws Error(kInternal): a model
  // without exact derivatives (the client's true models) cannot be linearized.
  virtual void Jacobian(const Eigen::VectorXd& x, const Eigen::VectorXd& u, double t,
                        Eigen::MatrixXd* a, Eigen::MatrixXd* b) const;

  // 0 for a single model.
  virtual int ensemble_size() const { return 0; }
  // 0 ≤ m < ensemble_size(); the member lives as long as this model.
  virtual const DynamicsModel& member(int m) const;

  // The fused rollout kernel's programs (model/kernel_form.hpp), or nullptr: the planners then
  // roll the model out through Derivative. Lives as long as the model.
  virtual const KernelForm* kernel_form() const { return nullptr; }
};

using ModelPtr = std::shared_ptr<const DynamicsModel>;

}  // namespace sindyrl
