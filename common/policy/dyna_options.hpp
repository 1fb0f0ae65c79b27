#pragma once
// agent.kind "dyna": the session's model learner plus a policy trained in its newest model
// after each publish (learner/dyna_learner.hpp). These are the `agent.policy` options.

#include <cstdint>
#include <optional>
#include <string_view>

#include "core/error.hpp"
#include "policy/policy.hpp"
#include "policy/sparse_policy.hpp"

namespace sindyrl {

struct DynaOptions {
  // Where the trainer's rollouts start: states drawn from the whole buffer, or from the
  // buffer's first states (an environment's initial states when every episode is pushed).
  enum class Start { kBuffer, kInitial };
  // background: act serves the newest trained policy while the next trains on the session's
  // own thread; sync: the request that published the model returns when training is done.
  enum class Train { kBackground, kSync };
  // policy: the policy's mean action; guided: the planner seeded with the policy's rollout.
  enum class ActMode { kPolicy, kGuided };
  enum class Serve { kNn, kSparse };
  // guided: whether the planner adds the value network's −V as its terminal cost (value, the
  // contract's behaviour, where the trainer has one) or plans with the rollout alone (none).
  enum class Terminal { kValue, kNone };

  PolicyTrainerOptions trainer;  // kind, policy network, seed, rollout length, ppo, gradient
  Train train = Train::kBackground;
  int64_t steps_per_fit = 200000;
  Start start = Start::kBuffer;
  // The buffer's first transitions that count as initial states (start: initial).
  static constexpr int64_t kInitialStates = 200;
  ActMode act = ActMode::kPolicy;
  Serve serve = Serve::kNn;
  Terminal terminal = Terminal::kValue;
  SparsePolicyOptions sparse;

  Issue Validate() const;  // "steps_per_fit", "ppo.clip", "sparse.library.polynomial_degree"
};

const char* DynaStartName(DynaOptions::Start s);  // "buffer", "initial"
const char* DynaTrainName(DynaOptions::Train t);  // "background", "sync"
const char* DynaActName(DynaOptions::ActMode a);  // "policy", "guided"
const char* DynaServeName(DynaOptions::Serve s);  // "nn", "sparse"
const char* DynaTerminalName(DynaOptions::Terminal t);  // "value", "none"
std::optional<DynaOptions::Start> ParseDynaStart(std::string_view name);
std::optional<DynaOptions::Train> ParseDynaTrain(std::string_view name);
std::optional<DynaOptions::ActMode> ParseDynaAct(std::string_view name);
std::optional<DynaOptions::Serve> ParseDynaServe(std::string_view name);
std::optional<DynaOptions::Terminal> ParseDynaTerminal(std::string_view name);
std::optional<PolicyTrainerOptions::Kind> ParsePolicyTrainerKind(std::string_view name);

}  // namespace sindyrl
