#pragma once
// The JSON of each learner kind, one file per kind (sparse_json.cpp: sindy and ls;
// nn_json.cpp; dqn_json.cpp): its configuration section, read and written, and the model report
// GET .../model answers. A new kind adds a file here and a case where these are dispatched
// (session_config_codec.cpp; the model report in session_json.cpp).

#include <nlohmann/json.hpp>
#include <vector>

#include "agent/dqn.hpp"
#include "codec/json_read.hpp"
#include "learner/model_snapshot.hpp"
#include "session/session_config.hpp"

namespace sindyrl::codec {

// The fields of `model` (every kind's, so a field of another kind is refused by its kind's
// reader with a message saying whose it is, not as unknown).
inline std::vector<const char*> ModelFields() {
  return {"kind", "form", "derivative", "mechanics", "library", "optimizer", "ensemble", "nn"};
}

// model.kind sindy, ls: `model` holds kind, derivative, library, optimizer and ensemble.
void ReadSparseModel(const json& model, bool request, ModelOptions* options);
json SparseModelOptionsToJson(const SessionConfig& config);
// features, coefficients, equations and fit{samples, rmse, nonzero, seconds, iterations}; for an
// ensemble also ensemble{n_models, aggregate, coefficients_std, inclusion_probability} and,
// when `members`, every member's coefficients.
void AddSparseReport(const SparseModel& model, const SessionConfig& config, bool members,
                     json* out);

// model.form mass_matrix (sindy, ls): form, features and coefficients of the right-hand side,
// mass_matrix (per velocity row: state, its left-hand terms and their coefficients), the
// implicit equations and fit{...} as for the sparse report; an ensemble's statistics (also of
// the mass-matrix rows) and, when `members`, every member's Ξ and mass-matrix rows.
void AddMassMatrixReport(const MassMatrixModel& model, const SessionConfig& config, bool members,
                         json* out);

// model.kind nn: `model` holds kind and nn.
void ReadNnModel(const json& model, bool request, ModelOptions* options);
json NnModelOptionsToJson(const ModelOptions& options);
// No Ξ (null, with a note), network{...} and fit{samples, rmse, seconds, steps, ...}.
// `model` may hold kind and nn (derivative and ensemble are refused: they are the sparse
// kinds').
void AddNnReport(const NnModel& model, const SessionConfig& config, json* out);

// agent.kind dqn: `agent` holds kind and the DQN's options.
void ReadDqnAgent(const json& agent, bool request, AgentOptions* options);
json DqnAgentOptionsToJson(const AgentOptions& options);
// No Ξ (null, with a note) and agent{...}: the Q-network and its training state.
void AddDqnReport(const DqnStats& stats, const SessionConfig& config, json* out);

// agent.kind dyna: `agent` holds kind and policy (the trainer, the network, training and
// acting, the sparse policy's library).
void ReadDynaAgent(const json& agent, bool request, AgentOptions* options);
json DynaAgentOptionsToJson(const AgentOptions& options, const SessionConfig& config);

// Shared by the kinds' readers.
// A library's options at `path` ("model.library", "agent.policy.sparse.library"); the model's
// library may carry the "dropped" list the session object reports.
void ReadLibrary(const json& lib, const std::string& path, bool request, LibraryOptions* out,
                 bool reports_dropped = false);
// polynomial_degree, include_bias, terms and angle_identities (as the library resolves it).
json LibraryOptionsToJson(const LibraryOptions& lib, AngleIdentities identities);
std::vector<int> HiddenSizes(const json& v, const std::string& field, bool request);
WeightInit ParseInit(const json& v, const std::string& field);
std::string Architecture(const std::vector<int>& layers);  // "3-64-64-2 relu, linear output"
// The fields of a report that has no library, Ξ or equations.
void NoCoefficients(const std::string& why, json* out);

}  // namespace sindyrl::codec
