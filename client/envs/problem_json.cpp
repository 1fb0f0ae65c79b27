// The one writer of a session body's problem part, from the ControlProblem the client's planner
// (the oracle) uses: the daemon reads back the problem the oracle plans with.

#include <stdexcept>
#include <string>
#include <vector>

#include "environment.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

json Vector(const Eigen::VectorXd& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v(i));
  return out;
}

json Pair(const std::vector<std::string>& names, int cos_index, int sin_index) {
  return {{"cos", names.at(static_cast<size_t>(cos_index))},
          {"sin", names.at(static_cast<size_t>(sin_index))}};
}

json Term(const CostTerm& c, const std::vector<std::string>& states,
          const std::vector<std::string>& actions) {
  const auto state = states.at(static_cast<size_t>(c.index));
  switch (c.kind) {
    case CostTerm::Kind::kAngle:
      return {{"angle", Pair(states, c.index, c.sin_index)},
              {"target", c.target},
              {"weight", c.weight}};
    case CostTerm::Kind::kState:
      return {{"state", state}, {"target", c.target}, {"weight", c.weight}};
    case CostTerm::Kind::kStateReference:
      return {{"state", state},
              {"reference",
               {{"sine",
                 {{"amplitude", c.reference.amplitude},
                  {"period", c.reference.period},
                  {"phase", c.reference.phase},
                  {"offset", c.reference.offset}}}}},
              {"weight", c.weight}};
    case CostTerm::Kind::kAction:
      return {{"action", actions.at(static_cast<size_t>(c.index))}, {"weight", c.weight}};
  }
  throw std::logic_error("unknown cost term kind");
}

}  // namespace

json WriteSessionProblem(const std::string& name, const std::vector<std::string>& state_names,
                         const std::vector<std::string>& action_names,
                         const ControlProblem& problem) {
  json terms = json::array();
  for (const CostTerm& c : problem.cost.terms())
    terms.push_back(Term(c, state_names, action_names));
  json out = {
      {"name", name},
      {"state_names", state_names},
      {"action_names", action_names},
      {"dt", problem.dt},
      {"action_bounds", {{"low", Vector(problem.u_low)}, {"high", Vector(problem.u_high)}}},
      {"cost", {{"terms", terms}}},
  };
  if (!problem.angles.empty()) {
    json angles = json::array();
    for (const AnglePair& a : problem.angles) {
      angles.push_back(Pair(state_names, a.cos_index, a.sin_index));
    }
    out["angles"] = angles;
  }
  return out;
}

}  // namespace sindyrl
