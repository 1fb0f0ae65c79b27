// The trainers' options, their checks, and the factory.

#include <cmath>

#include "policy/gradient_trainer.hpp"
#include "policy/policy.hpp"
#include "policy/ppo_trainer.hpp"

namespace sindyrl {

Issue GradientOptions::Validate() const {
  if (horizon < 1 || horizon > 1000) return FieldIssue{"horizon", IntegerRange(1, 1000)};
  if (batch < 1 || batch > 100000) return FieldIssue{"batch", IntegerRange(1, 100000)};
  if (!(learning_rate > 0 && learning_rate <= 1)) {
    return FieldIssue{"learning_rate", "must be a number in (0, 1]"};
  }
  if (!(gamma > 0 && gamma <= 1)) return FieldIssue{"gamma", "must be a number in (0, 1]"};
  if (!(grad_clip >= 0 && std::isfinite(grad_clip))) {
    return FieldIssue{"grad_clip", "must be a finite number >= 0 (0: none)"};
  }
  return std::nullopt;
}

Issue PpoOptions::Validate() const {
  const auto unit = [](double v) { return v > 0 && v <= 1; };
  if (!unit(learning_rate)) return FieldIssue{"learning_rate", "must be a number in (0, 1]"};
  if (!unit(gamma)) return FieldIssue{"gamma", "must be a number in (0, 1]"};
  if (!(lambda >= 0 && lambda <= 1)) return FieldIssue{"lambda", "must be a number in [0, 1]"};
  if (!unit(clip)) return FieldIssue{"clip", "must be a number in (0, 1]"};
  if (batch < 1 || batch > 1000000) return FieldIssue{"batch", IntegerRange(1, 1000000)};
  if (minibatch < 1 || minibatch > batch) {
    return FieldIssue{"minibatch", "must be an integer from 1 to batch"};
  }
  if (epochs < 1 || epochs > 1000) return FieldIssue{"epochs", IntegerRange(1, 1000)};
  if (!(value_clip >= 0 && std::isfinite(value_clip))) {
    return FieldIssue{"value_clip", "must be a finite number >= 0 (0: none)"};
  }
  if (!(grad_clip >= 0 && std::isfinite(grad_clip))) {
    return FieldIssue{"grad_clip", "must be a finite number >= 0 (0: none)"};
  }
  if (!(value_coef >= 0 && std::isfinite(value_coef))) {
    return FieldIssue{"value_coef", "must be a finite number >= 0"};
  }
  if (!(entropy_coef >= 0 && std::isfinite(entropy_coef))) {
    return FieldIssue{"entropy_coef", "must be a finite number >= 0"};
  }
  for (size_t i = 0; i < value_hidden.size(); ++i) {
    if (value_hidden[i] < 1 || value_hidden[i] > 1024) {
      return FieldIssue{"value_hidden[" + std::to_string(i) + "]", IntegerRange(1, 1024)};
    }
  }
  return std::nullopt;
}

Issue PolicyTrainerOptions::Validate() const {
  if (Issue issue = policy.Validate()) return issue;
  if (rollout_length < 1 || rollout_length > 100000) {
    return FieldIssue{"rollout_length", IntegerRange(1, 100000)};
  }
  // Both blocks, whichever trains: a session stores and echoes both, and a value it would
  // refuse under the other trainer is refused now rather than kept silently.
  if (Issue issue = gradient.Validate()) return issue->Under("gradient");
  if (Issue issue = ppo.Validate()) return issue->Under("ppo");
  return std::nullopt;
}

const char* PolicyTrainerKindName(PolicyTrainerOptions::Kind kind) {
  return kind == PolicyTrainerOptions::Kind::kGradient ? "gradient" : "ppo";
}

std::unique_ptr<PolicyTrainer> MakePolicyTrainer(const PolicyTrainerOptions& options, int state_dim,
                                                 const Eigen::VectorXd& u_low,
                                                 const Eigen::VectorXd& u_high) {
  if (Issue issue = options.Validate()) throw FieldError(*issue);
  switch (options.kind) {
    case PolicyTrainerOptions::Kind::kGradient:
      return std::make_unique<GradientTrainer>(options, state_dim, u_low, u_high);
    case PolicyTrainerOptions::Kind::kPpo:
      return std::make_unique<PpoTrainer>(options, state_dim, u_low, u_high);
  }
  throw Error(ErrorCode::kInternal, "unknown policy trainer");
}

}  // namespace sindyrl
