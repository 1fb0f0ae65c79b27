// The environments MakeEnvironment knows, in the order the CLI lists them: a new environment is
// its own file (client/envs/) and its factory declared and listed here. Each name is its
// environment's name(); nothing else states it.

#include <stdexcept>

#include "shared.hpp"

namespace sindyrl {

// Each defined in its environment's file.
namespace envs {
std::unique_ptr<Environment> MakeDefaultPendulum();
std::unique_ptr<Environment> MakeOscillator();
std::unique_ptr<Environment> MakeGymPendulum();
std::unique_ptr<Environment> MakeCartpole();
std::unique_ptr<Environment> MakeDefaultCartDoublePendulum();
}  // namespace envs

namespace {

using Factory = std::unique_ptr<Environment> (*)();
constexpr Factory kRegistry[] = {
    &envs::MakeDefaultPendulum,
    &envs::MakeOscillator,
    &envs::MakeGymPendulum,
    &envs::MakeCartpole,
    &envs::MakeDefaultCartDoublePendulum,
};

}  // namespace

const std::vector<std::string>& EnvironmentNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const Factory make : kRegistry) out.push_back(make()->name());
    return out;
  }();
  return names;
}

std::unique_ptr<Environment> MakeEnvironment(const std::string& name) {
  for (const Factory make : kRegistry) {
    std::unique_ptr<Environment> env = make();
    if (env->name() == name) return env;
  }
  std::string known;
  for (const std::string& n : EnvironmentNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown environment '" + name + "'; expected one of: " + known);
}

EnvReport ReportOf(const std::string& name) { return MakeEnvironment(name)->report(); }

}  // namespace sindyrl
