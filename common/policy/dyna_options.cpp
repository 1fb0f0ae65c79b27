// agent.policy's checks and names.

#include "policy/dyna_options.hpp"

#include <string>

namespace sindyrl {
namespace {

template <typename E, size_t N>
std::optional<E> ParseName(std::string_view name, const E (&values)[N], const char* (*fn)(E)) {
  for (E v : values) {
    if (name == fn(v)) return v;
  }
  return std::nullopt;
}

}  // namespace

Issue DynaOptions::Validate() const {
  if (Issue issue = trainer.Validate()) {
    // The trainer names its rollout's length as the core does; the contract nests it.
    if (issue->field == "rollout_length") issue->field = "rollout.length";
    return issue;
  }
  if (steps_per_fit < 1 || steps_per_fit > 100000000) {
    return FieldIssue{"steps_per_fit", IntegerRange(1, 100000000)};
  }
  if (Issue issue = sparse.Validate()) return issue->Under("sparse");
  return std::nullopt;
}

const char* DynaStartName(DynaOptions::Start s) {
  switch (s) {
    case DynaOptions::Start::kBuffer:
      return "buffer";
    case DynaOptions::Start::kInitial:
      return "initial";
  }
  return "buffer";
}

const char* DynaTrainName(DynaOptions::Train t) {
  switch (t) {
    case DynaOptions::Train::kBackground:
      return "background";
    case DynaOptions::Train::kSync:
      return "sync";
  }
  return "background";
}

const char* DynaActName(DynaOptions::ActMode a) {
  switch (a) {
    case DynaOptions::ActMode::kPolicy:
      return "policy";
    case DynaOptions::ActMode::kGuided:
      return "guided";
  }
  return "policy";
}

const char* DynaServeName(DynaOptions::Serve s) {
  switch (s) {
    case DynaOptions::Serve::kNn:
      return "nn";
    case DynaOptions::Serve::kSparse:
      return "sparse";
  }
  return "nn";
}

const char* DynaTerminalName(DynaOptions::Terminal t) {
  switch (t) {
    case DynaOptions::Terminal::kValue:
      return "value";
    case DynaOptions::Terminal::kNone:
      return "none";
  }
  return "value";
}

std::optional<DynaOptions::Start> ParseDynaStart(std::string_view name) {
  static constexpr DynaOptions::Start kAll[] = {DynaOptions::Start::kBuffer,
                                                DynaOptions::Start::kInitial};
  return ParseName(name, kAll, &DynaStartName);
}

std::optional<DynaOptions::Train> ParseDynaTrain(std::string_view name) {
  static constexpr DynaOptions::Train kAll[] = {DynaOptions::Train::kBackground,
                                                DynaOptions::Train::kSync};
  return ParseName(name, kAll, &DynaTrainName);
}

std::optional<DynaOptions::ActMode> ParseDynaAct(std::string_view name) {
  static constexpr DynaOptions::ActMode kAll[] = {DynaOptions::ActMode::kPolicy,
                                                  DynaOptions::ActMode::kGuided};
  return ParseName(name, kAll, &DynaActName);
}

std::optional<DynaOptions::Serve> ParseDynaServe(std::string_view name) {
  static constexpr DynaOptions::Serve kAll[] = {DynaOptions::Serve::kNn,
                                                DynaOptions::Serve::kSparse};
  return ParseName(name, kAll, &DynaServeName);
}

std::optional<DynaOptions::Terminal> ParseDynaTerminal(std::string_view name) {
  static constexpr DynaOptions::Terminal kAll[] = {DynaOptions::Terminal::kValue,
                                                   DynaOptions::Terminal::kNone};
  return ParseName(name, kAll, &DynaTerminalName);
}

std::optional<PolicyTrainerOptions::Kind> ParsePolicyTrainerKind(std::string_view name) {
  static constexpr PolicyTrainerOptions::Kind kAll[] = {PolicyTrainerOptions::Kind::kPpo,
                                                        PolicyTrainerOptions::Kind::kGradient};
  return ParseName(name, kAll, &PolicyTrainerKindName);
}

}  // namespace sindyrl
