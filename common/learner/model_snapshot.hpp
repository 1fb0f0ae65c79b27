#pragma once
// One fitted model and where it came from, as a session publishes it: immutable once
// published, shared by planners, the model history, the store and the API. The fitted model
// is one alternative per family of model kinds; a new family adds an alternative here and a
// learner that fits it (learner.hpp), and its codecs say how it reads and travels.

#include <cstdint>
#include <memory>
#include <variant>

#include "mechanics/mass_matrix_model.hpp"
#include "model/dynamics_model.hpp"
#include "model/nn_model.hpp"
#include "model/sparse_model.hpp"
#include "session/session_config.hpp"

namespace sindyrl {

struct ModelSnapshot {
  using Fitted = std::variant<std::shared_ptr<const SparseModel>, std::shared_ptr<const NnModel>,
                              std::shared_ptr<const MassMatrixModel>>;

  int64_t version = 0;
  int64_t at_transition = 0;  // buffer's total_pushed() when the fit's window was taken
  Fitted model;

  ModelKind kind() const;
  ModelPtr dynamics() const;  // what planners and predict roll out
  double fit_seconds() const;
  const SparseModel* sparse() const;           // null unless kind sindy or ls, form explicit
  const MassMatrixModel* mass_matrix() const;  // null unless form mass_matrix
  const NnModel* nn() const;                   // null unless kind nn
};
using SnapshotPtr = std::shared_ptr<const ModelSnapshot>;

}  // namespace sindyrl
