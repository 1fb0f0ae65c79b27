#pragma once
// The names of the client's environments and agents, each written once here: the environment
// registry, the agent catalogue, the paper's experiment rows and the report's sections use
// these constants, so a name is spelled in one place (the daemon's kind names are its tables').

namespace sindyrl::names {

// Environments (`sindyrl run ENV`, results.json's "env").
inline constexpr const char* kPendulum = "pendulum";
inline constexpr const char* kOscillator = "oscillator";
inline constexpr const char* kCartpole = "cartpole";
inline constexpr const char* kGymPendulum = "gym-pendulum";
inline constexpr const char* kCartDoublePendulum = "cart-double-pendulum";

// Agents (`--agent NAME`, results.json's "agent").
inline constexpr const char* kSindy = "sindy";
inline constexpr const char* kSindyOffline = "sindy-offline";
inline constexpr const char* kLs = "ls";
inline constexpr const char* kNn = "nn";
inline constexpr const char* kDqn = "dqn";
inline constexpr const char* kDqnRef = "dqn-ref";
inline constexpr const char* kDqnRefTrained = "dqn-ref-trained";
inline constexpr const char* kDyna = "dyna";
inline constexpr const char* kDynaGuided = "dyna-guided";
inline constexpr const char* kOracle = "oracle";
inline constexpr const char* kZero = "zero";

}  // namespace sindyrl::names
