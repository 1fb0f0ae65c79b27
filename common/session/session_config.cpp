#include "session/session_config.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <vector>

#include "core/names.hpp"

namespace sindyrl {
namespace {

std::string Indexed(const std::string& name, size_t i) {
  return name + "[" + std::to_string(i) + "]";
}

Issue CheckNames(const std::vector<std::string>& names, const std::string& field) {
  if (names.empty()) return FieldIssue{field, "must name at least one component"};
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string& n = names[i];
    if (n.empty()) return FieldIssue{Indexed(field, i), "must not be empty"};
    if (n.size() > kMaxVariableNameLength) {
      return FieldIssue{Indexed(field, i),
                        "is longer than " + std::to_string(kMaxVariableNameLength) + " characters"};
    }
    if (!IsVariableName(n)) {
      return FieldIssue{Indexed(field, i),
                        "('" + ShownText(n, kShownName) +
                            "') must be a name of letters, digits and '_' that does not start "
                            "with a digit",
                        false};
    }
  }
  return std::nullopt;
}

Issue CheckCost(const Cost& cost, const SessionConfig& c) {
  const std::vector<CostTerm>& terms = cost.terms();
  if (terms.empty()) return FieldIssue{"terms", "must hold at least one term"};
  for (size_t i = 0; i < terms.size(); ++i) {
    const CostTerm& t = terms[i];
    const std::string f = Indexed("terms", i);
    const int bound = t.kind == CostTerm::Kind::kAction ? c.action_dim() : c.state_dim();
    if (t.index < 0 || t.index >= bound ||
        (t.kind == CostTerm::Kind::kAngle &&
         (t.sin_index < 0 || t.sin_index >= c.state_dim() || t.sin_index == t.index))) {
      return FieldIssue{f, "names a component this session does not have"};
    }
    if (!(std::isfinite(t.weight) && t.weight >= 0)) {
      return FieldIssue{f + ".weight", "must be >= 0"};
    }
    if (!std::isfinite(t.target)) return FieldIssue{f + ".target", "must be a finite number"};
    if (t.kind == CostTerm::Kind::kStateReference) {
      const SineReference& r = t.reference;
      if (!(r.period > 0 && std::isfinite(r.period))) {
        return FieldIssue{f + ".reference.sine.period", "must be > 0"};
      }
      if (!std::isfinite(r.amplitude) || !std::isfinite(r.phase) || !std::isfinite(r.offset)) {
        return FieldIssue{f + ".reference.sine", "must hold finite numbers"};
      }
    }
  }
  return std::nullopt;
}

Issue CheckModel(const ModelOptions& m) {
  if (!IsSparse(m.kind)) {
    if (Issue i = m.nn.Validate()) return i->Under("nn");
    if (m.ensemble) return FieldIssue{"ensemble", "applies to model.kind sindy and ls only"};
    if (m.derivative != DerivativeTarget::kForward) {
      return FieldIssue{"derivative",
                        "applies to model.kind sindy and ls only (nn learns forward differences)",
                        false};
    }
    return std::nullopt;
  }
  if (Issue i = m.library.Validate()) return i->Under("library");
  if (Issue i = m.kind == ModelKind::kLs ? m.ridge.Validate() : m.stlsq.Validate()) {
    return i->Under("optimizer");
  }
  if (m.ensemble) {
    if (Issue i = m.ensemble->Validate()) return i->Under("ensemble");
  }
  return std::nullopt;
}

// The mass-matrix form's own rules; mechanics' names are resolved to states already.
Issue CheckForm(const SessionConfig& c) {
  const ModelOptions& m = c.model;
  if (m.form == ModelForm::kExplicit) {
    if (!m.mechanics.empty()) {
      return FieldIssue{"mechanics", "applies to model.form mass_matrix only", false};
    }
    return std::nullopt;
  }
  if (!IsSparse(m.kind)) {
    return FieldIssue{"form", "mass_matrix applies to model.kind sindy and ls only", false};
  }
  if (m.ensemble && m.ensemble->library_ensemble) {
    return FieldIssue{"ensemble.library_ensemble",
                      "does not apply to model.form mass_matrix (its libraries are structured); "
                      "set it false",
                      false};
  }
  if (m.derivative == DerivativeTarget::kDiscrete) {
    return FieldIssue{"derivative",
                      "is discrete, but model.form mass_matrix is continuous: use forward or "
                      "midpoint",
                      false};
  }
  if (m.mechanics.empty()) {
    return FieldIssue{"mechanics", "is required with model.form mass_matrix", false};
  }
  if (Issue i = m.mechanics.Validate(c.state_names, c.angles)) return i->Under("mechanics");
  return std::nullopt;
}

Issue CheckAgent(const SessionConfig& c) {
  if (c.agent.kind == AgentKind::kDyna) {
    if (Issue i = c.agent.dyna.Validate()) return i->Under("policy");
    return std::nullopt;
  }
  if (c.agent.kind != AgentKind::kDqn) return std::nullopt;
  const DqnOptions& d = c.agent.dqn;
  if (Issue i = d.Validate()) return i;
  if (c.action_dim() != 1) {
    return FieldIssue{"kind", "dqn supports exactly one action; action_names has " +
                                  std::to_string(c.action_dim())};
  }
  if (d.observation == DqnObservation::kStateReference &&
      DqnReferences(c.cost, d.observation).empty()) {
    return FieldIssue{"observation",
                      "state+reference needs a cost term with a sine reference; cost.terms has "
                      "none"};
  }
  return std::nullopt;
}

}  // namespace

const char* AgentKindName(AgentKind kind) {
  switch (kind) {
    case AgentKind::kMbrl:
      return "mbrl";
    case AgentKind::kDqn:
      return "dqn";
    case AgentKind::kDyna:
      return "dyna";
  }
  return "mbrl";
}

std::optional<AgentKind> ParseAgentKind(std::string_view name) {
  for (const AgentKindRow& r : kAgentKinds) {
    if (name == AgentKindName(r.kind)) return r.kind;
  }
  return std::nullopt;
}

std::string AgentKindList(const char* last) {
  std::vector<std::string> names;
  for (const AgentKindRow& r : kAgentKinds) names.emplace_back(AgentKindName(r.kind));
  return JoinNames(names, last);
}

std::string AgentRefusedHint(AgentKind kind) {
  std::vector<std::string> with_options;
  for (const AgentKindRow& r : kAgentKinds) {
    if (r.options) with_options.emplace_back(AgentKindName(r.kind));
  }
  return std::string(" for agent.kind ") + AgentKindName(kind) + " (only " +
         JoinNames(with_options, " and ") + " take options)";
}

bool IsVariableName(std::string_view name) {
  if (name.empty() || name.size() > kMaxVariableNameLength) return false;
  if (std::isdigit(static_cast<unsigned char>(name[0]))) return false;
  return std::all_of(name.begin(), name.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_';
  });
}

size_t Utf8Length(std::string_view text) {
  return static_cast<size_t>(std::count_if(text.begin(), text.end(), [](char ch) {
    return (static_cast<unsigned char>(ch) & 0xC0) != 0x80;
  }));
}

ControlProblem SessionConfig::Problem() const {
  ControlProblem p;
  p.dt = dt;
  p.u_low = u_low;
  p.u_high = u_high;
  p.angles = angles;
  p.cost = cost;
  return p;
}

std::vector<std::string> SessionConfig::variable_names() const {
  std::vector<std::string> names = state_names;
  names.insert(names.end(), action_names.begin(), action_names.end());
  return names;
}

Issue SessionConfig::ValidateNames() const {
  if (Utf8Length(name) > kMaxNameCharacters) {
    return FieldIssue{"name",
                      "is longer than " + std::to_string(kMaxNameCharacters) + " characters"};
  }
  if (Issue i = CheckNames(state_names, "state_names")) return i;
  if (Issue i = CheckNames(action_names, "action_names")) return i;
  {
    std::set<std::string> seen;
    const std::vector<std::string> all = variable_names();
    for (size_t i = 0; i < all.size(); ++i) {
      if (!seen.insert(all[i]).second) {
        const bool state = i < state_names.size();
        return FieldIssue{
            state ? Indexed("state_names", i) : Indexed("action_names", i - state_names.size()),
            "('" + ShownText(all[i], kShownName) +
                "') repeats a name; state and action names must be unique",
            false};
      }
    }
  }
  return std::nullopt;
}

Issue SessionConfig::Validate() const {
  if (Issue i = ValidateNames()) return i;
  if (!(std::isfinite(dt) && dt > 0)) return FieldIssue{"dt", "must be > 0"};
  if (u_low.size() != action_dim()) {
    return FieldIssue{"action_bounds.low", "has " + std::to_string(u_low.size()) +
                                               " values; this session's action has " +
                                               std::to_string(action_dim())};
  }
  if (u_high.size() != action_dim()) {
    return FieldIssue{"action_bounds.high", "has " + std::to_string(u_high.size()) +
                                                " values; this session's action has " +
                                                std::to_string(action_dim())};
  }
  for (int j = 0; j < action_dim(); ++j) {
    const std::string low = Indexed("action_bounds.low", static_cast<size_t>(j));
    const std::string high = Indexed("action_bounds.high", static_cast<size_t>(j));
    if (!std::isfinite(u_low(j))) return FieldIssue{low, "must be a finite number"};
    if (!std::isfinite(u_high(j))) return FieldIssue{high, "must be a finite number"};
    if (!(u_low(j) < u_high(j))) {
      char values[96];
      std::snprintf(values, sizeof values, " (%.17g vs %.17g)", u_low(j), u_high(j));
      return FieldIssue{low, "must be below " + high + values, false};
    }
    // Uniform draws scale by the span: it must be a finite number too.
    if (!std::isfinite(u_high(j) - u_low(j))) {
      return FieldIssue{high,
                        "- " + low + " overflows; the span of the bounds must be a finite number"};
    }
  }
  std::vector<int> used;
  for (size_t i = 0; i < angles.size(); ++i) {
    const AnglePair& p = angles[i];
    const std::string f = Indexed("angles", i);
    if (p.cos_index < 0 || p.cos_index >= state_dim() || p.sin_index < 0 ||
        p.sin_index >= state_dim()) {
      return FieldIssue{f, "names a state this session does not have"};
    }
    if (p.cos_index == p.sin_index) return FieldIssue{f + ".cos", "and " + f + ".sin must differ"};
    for (int s : {p.cos_index, p.sin_index}) {
      if (std::find(used.begin(), used.end(), s) != used.end()) {
        return FieldIssue{f, "uses state " + state_names[static_cast<size_t>(s)] +
                                 ", which is already in an angle pair"};
      }
      used.push_back(s);
    }
  }
  // A dqn session does not use model, refit or planner, but keeps and echoes them as given,
  // so they are checked the same way.
  if (Issue i = CheckModel(model)) return i->Under("model");
  if (Issue i = CheckForm(*this)) return i->Under("model");
  if (Issue i = CheckAgent(*this)) return i->Under("agent");
  if (buffer_capacity < 1) return FieldIssue{"buffer.capacity", IntegerAtLeast(1)};
  if (refit.every < 0) return FieldIssue{"refit.every", IntegerAtLeast(0)};
  if (refit.window < 0) return FieldIssue{"refit.window", IntegerAtLeast(0)};
  if (refit.min_samples < 0) return FieldIssue{"refit.min_samples", IntegerAtLeast(0)};
  if (refit.half_life && !(std::isfinite(*refit.half_life) && *refit.half_life > 0)) {
    return FieldIssue{"refit.half_life", "must be a finite number > 0 (transitions)"};
  }
  if (Issue i = planner.Validate()) return i->Under("planner");
  if (planner.uncertainty != Uncertainty::kAggregate && !model.ensemble) {
    return FieldIssue{"planner.uncertainty.mode",
                      std::string("is ") + UncertaintyName(planner.uncertainty) +
                          ", which needs model.ensemble; without an ensemble only aggregate is "
                          "valid",
                      false};
  }
  if (Issue i = CheckCost(cost, *this)) return i->Under("cost");
  if (history_limit < 1) return FieldIssue{"history_limit", IntegerAtLeast(1)};
  return std::nullopt;
}

AngleIdentities SessionConfig::angle_identities() const {
  return model.library.angle_identities.value_or(angles.empty() ? AngleIdentities::kKeep
                                                                : AngleIdentities::kReduce);
}

FitRows SessionConfig::fit_rows(const FeatureLibrary* library) const {
  return FitRows{library, model.derivative, dt, angles, refit.half_life};
}

double SessionConfig::library_features() const {
  if (model.form == ModelForm::kMassMatrix) {
    const double na = static_cast<double>(model.mechanics.angle_pairs().size());
    const double nv = model.mechanics.size(), nu = action_dim();
    const double k = 1 + 2 * na + na * (2 * na + 1) - na;  // φ without the sᵢ²
    return k * (nv - 1) + k * (1 + nu + nv + nv * (nv + 1) / 2);
  }
  return model.library.CountFeatures(state_dim() + action_dim());
}

std::vector<int> SessionConfig::nn_layers() const {
  std::vector<int> sizes{state_dim() + action_dim()};
  sizes.insert(sizes.end(), model.nn.hidden.begin(), model.nn.hidden.end());
  sizes.push_back(state_dim());
  return sizes;
}

int SessionConfig::dqn_observation_size() const {
  return DqnObservationSize(state_dim(), cost, agent.dqn.observation);
}

std::vector<int> SessionConfig::dqn_layers() const {
  return DqnLayerSizes(dqn_observation_size(), agent.dqn);
}

int64_t ParameterCount(const std::vector<int>& layers) {
  int64_t n = 0;
  for (size_t l = 0; l + 1 < layers.size(); ++l) {
    n += (static_cast<int64_t>(layers[l]) + 1) * layers[l + 1];
  }
  return n;
}

}  // namespace sindyrl
