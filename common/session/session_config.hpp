#pragma once
// A session's whole configuration: what it learns (model and agent kinds with their options),
// how it refits, how it plans and what it costs. One Validate() checks all of it and names the
// first wrong field by a neutral id; the sizes other parts derive from a configuration (the
// library's feature count, a network's layers and parameters) are computed here, once.

#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "agent/dqn.hpp"
#include "core/error.hpp"
#include "cost/cost.hpp"
#include "library/feature_library.hpp"
#include "mechanics/mechanics.hpp"
#include "model/model_kind.hpp"
#include "model/nn_model.hpp"
#include "optimizer/ensemble.hpp"
#include "optimizer/stlsq.hpp"
#include "planner/planner.hpp"
#include "policy/dyna_options.hpp"
#include "replay/fit_rows.hpp"

namespace sindyrl {

// Who chooses actions: the model-based agent (a learned model inside the planner), the
// model-free DQN baseline, which ignores `model` and `planner` and learns from the costs, or
// Dyna: the model-based agent's model plus a policy trained inside it (agent.policy).
// A new kind: its name in AgentKindName, its row in kAgentKinds, its learner
// (learner/learner.cpp), its JSON (server/codec/kind_codecs.hpp) and its limits (budget.cpp).
enum class AgentKind { kMbrl, kDqn, kDyna };
const char* AgentKindName(AgentKind kind);  // "mbrl", "dqn", "dyna"
std::optional<AgentKind> ParseAgentKind(std::string_view name);

struct AgentKindRow {
  AgentKind kind;
  bool options;  // agent.* fields beyond kind (mbrl has none)
};
inline constexpr AgentKindRow kAgentKinds[] = {
    {AgentKind::kMbrl, false}, {AgentKind::kDqn, true}, {AgentKind::kDyna, true}};
// "mbrl, dqn or dyna" (`last` between the last two).
std::string AgentKindList(const char* last = " or ");
// " for agent.kind mbrl (only dqn and dyna take options)": what refuses a kind's fields.
std::string AgentRefusedHint(AgentKind kind);

struct ModelOptions {
  ModelKind kind = ModelKind::kSindy;
  // sindy, ls: ẋ = Θ·Ξᵀ, or M(q)·ẇ = r over `mechanics` (mechanics/mass_matrix_basis.hpp),
  // which then replaces `library`.
  ModelForm form = ModelForm::kExplicit;
  Mechanics mechanics;
  // What the sparse kinds regress (replay/fit_rows.hpp); nn learns forward differences.
  DerivativeTarget derivative = DerivativeTarget::kForward;
  LibraryOptions library;                   // sindy, ls
  StlsqOptions stlsq;                       // sindy
  RidgeOptions ridge;                       // ls
  std::optional<EnsembleOptions> ensemble;  // sindy, ls: E-SINDy members (optimizer/ensemble)
  NnOptions nn;                             // nn
};

struct AgentOptions {
  AgentKind kind = AgentKind::kMbrl;
  DqnOptions dqn;    // dqn
  DynaOptions dyna;  // dyna: the contract's agent.policy
};

struct RefitOptions {
  int64_t every = 25;         // automatic refit after this many new transitions; 0: manual only
  int64_t window = 400;       // most recent transitions to fit on; 0: the whole buffer
  int64_t min_samples = 100;  // no automatic refit below this buffer size
  // Forgetting: the window's row of age a weighs 2^(−a/half_life) (replay/fit_rows.hpp).
  std::optional<double> half_life;
};

inline constexpr size_t kMaxNameCharacters = 256;  // `name`, in Unicode characters
inline constexpr size_t kMaxVariableNameLength = 64;

struct SessionConfig {
  std::string name;
  std::vector<std::string> state_names;
  std::vector<std::string> action_names;
  double dt = 0.05;
  Eigen::VectorXd u_low, u_high;
  std::vector<AnglePair> angles;
  ModelOptions model;
  AgentOptions agent;
  int64_t buffer_capacity = 100000;
  RefitOptions refit;
  PlannerOptions planner;
  Cost cost;
  int history_limit = 50;  // models kept in the history, oldest dropped first

  int state_dim() const { return static_cast<int>(state_names.size()); }
  int action_dim() const { return static_cast<int>(action_names.size()); }
  ControlProblem Problem() const;
  // All variable names, states then actions (the library's inputs).
  std::vector<std::string> variable_names() const;

  // The first wrong field by its id in the configuration's own layout ("planner.horizon",
  // "state_names[1]", "buffer.capacity", "action_bounds.low[0]"), or nothing. Covers what the
  // core needs to run the session; a library term's grammar is checked when the library is
  // built (Session's constructor throws FieldError "model.library.terms[i]"). What a daemon is
  // willing to serve (sizes, budgets) is the server's to check.
  Issue Validate() const;
  // The part of Validate that checks the names (non-empty, identifiers, unique): whoever
  // resolves names to indices (cost terms, angle pairs) checks these first.
  Issue ValidateNames() const;

  // What the library does with the angle pairs' identity when angle_identities is not given.
  AngleIdentities angle_identities() const;
  // The rows the sparse kinds regress, over `library` (which must outlive the result).
  FitRows fit_rows(const FeatureLibrary* library) const;

  // Derived sizes.
  // Sparse kinds, an upper bound (a double: CountFeatures); for the mass-matrix form, the
  // columns of one velocity row's regression.
  double library_features() const;
  std::vector<int> nn_layers() const;   // model.kind nn: input, hidden..., output
  int dqn_observation_size() const;     // agent.kind dqn
  std::vector<int> dqn_layers() const;  // agent.kind dqn: observation, hidden..., actions
};

// Weights and biases of a dense network with these layer sizes.
int64_t ParameterCount(const std::vector<int>& layers);

// Whether `name` is a variable name: letters, digits and '_', not starting with a digit, at
// most kMaxVariableNameLength bytes.
bool IsVariableName(std::string_view name);

// Unicode characters in UTF-8 text (bytes that do not start a sequence are not counted).
size_t Utf8Length(std::string_view text);

}  // namespace sindyrl
