#pragma once
// A continuous-time dynamics model ẋ = f(x, u, t), evaluated for a whole batch at once.
// Models are immutable once built (shared as std::shared_ptr<const DynamicsModel>); per-call
// scratch memory belongs to the caller, so one model serves many concurrent planners.

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

namespace sindyrl {

// Caller-owned scratch buffers a model may resize and reuse between calls.
struct ModelScratch {
  std::vector<Eigen::MatrixXd> buffers;
};

class DynamicsModel {
 public:
  virtual ~DynamicsModel() = default;
  virtual std::string kind() const = 0;
  virtual int state_dim() const = 0;
  virtual int action_dim() const = 0;
  // Row i of xdot = f(row i of x, row i of u, t). x: n × nx, u: n × nu; xdot resized n × nx.
  virtual void Derivative(const Eigen::MatrixXd& x, const Eigen::MatrixXd& u, double t,
                          Eigen::MatrixXd* xdot, ModelScratch* scratch) const = 0;
};

using ModelPtr = std::shared_ptr<const DynamicsModel>;

}  // namespace sindyrl
