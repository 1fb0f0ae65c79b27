#include "learner/model_snapshot.hpp"

namespace sindyrl {

ModelKind ModelSnapshot::kind() const {
  if (const SparseModel* s = sparse()) return s->model_kind();
  if (const MassMatrixModel* m = mass_matrix()) return m->model_kind();
  return ModelKind::kNn;
}

ModelPtr ModelSnapshot::dynamics() const {
  return std::visit([](const auto& m) -> ModelPtr { return m; }, model);
}

double ModelSnapshot::fit_seconds() const {
  if (const SparseModel* s = sparse()) return s->fit().seconds;
  if (const MassMatrixModel* m = mass_matrix()) return m->fit().seconds;
  if (const NnModel* n = nn()) return n->report().seconds;
  return 0.0;
}

const SparseModel* ModelSnapshot::sparse() const {
  const auto* p = std::get_if<std::shared_ptr<const SparseModel>>(&model);
  return p ? p->get() : nullptr;
}

const MassMatrixModel* ModelSnapshot::mass_matrix() const {
  const auto* p = std::get_if<std::shared_ptr<const MassMatrixModel>>(&model);
  return p ? p->get() : nullptr;
}

const NnModel* ModelSnapshot::nn() const {
  const auto* p = std::get_if<std::shared_ptr<const NnModel>>(&model);
  return p ? p->get() : nullptr;
}

}  // namespace sindyrl
