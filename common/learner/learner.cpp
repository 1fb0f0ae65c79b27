#include "learner/learner.hpp"

#include "learner/dqn_learner.hpp"
#include "learner/mass_matrix_learner.hpp"
#include "learner/nn_learner.hpp"
#include "learner/sparse_learner.hpp"

namespace sindyrl {

std::unique_ptr<Learner> MakeLearner(const SessionConfig& config) {
  if (config.agent.kind == AgentKind::kDqn) return std::make_unique<DqnLearner>(config);
  switch (config.model.kind) {
    case ModelKind::kSindy:
    case ModelKind::kLs:
      if (config.model.form == ModelForm::kMassMatrix) {
        return std::make_unique<MassMatrixLearner>(config);
      }
      return std::make_unique<SparseLearner>(config);
    case ModelKind::kNn:
      return std::make_unique<NnLearner>(config);
  }
  throw Error(ErrorCode::kInternal, "MakeLearner: unknown model kind");
}

}  // namespace sindyrl
