#include "learner/learner.hpp"

#include "learner/dqn_learner.hpp"
#include "learner/dyna_learner.hpp"
#include "learner/mass_matrix_learner.hpp"
#include "learner/nn_learner.hpp"
#include "learner/sparse_learner.hpp"

namespace sindyrl {

namespace {

// The learner of the model kind alone (mbrl's, and what dyna wraps).
std::unique_ptr<Learner> MakeModelLearner(const SessionConfig& config) {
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

}  // namespace

std::unique_ptr<Learner> MakeLearner(const SessionConfig& config) {
  switch (config.agent.kind) {
    case AgentKind::kDqn:
      return std::make_unique<DqnLearner>(config);
    case AgentKind::kDyna:
      return std::make_unique<DynaLearner>(config, MakeModelLearner(config));
    case AgentKind::kMbrl:
      return MakeModelLearner(config);
  }
  throw Error(ErrorCode::kInternal, "MakeLearner: unknown agent kind");
}

}  // namespace sindyrl
