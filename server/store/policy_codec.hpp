#pragma once
// The binary form of a dyna session's trained policy (record type kPolicy): everything GET
// .../policy and act need, doubles bit for bit, so a restarted daemon serves the same actions.
// Layout 2 (docs/operations.md, "Record format"):
//
//   [u8 layout 2][i64 version][i64 model_version][string trainer]
//   policy:  network, u_low, u_high (vectors), log_std, obs_mean, obs_std (1 × n matrices)
//   value:   u8 0, or u8 1 then a network and f64 value_scale (ppo; layout 1 has no scale)
//   sparse:  u8 0 (no distillation), or u8 1, coefficients (nu × features), feature names;
//            the library itself is rebuilt from the session's configuration
//   f64 sparse_error, f64 sparse_return, f64 policy_return,
//   i64 iterations, i64 surrogate_steps, f64 seconds,
//   u32 n, n × (i64 policy_version, i64 model_version, f64 surrogate_return, f64 seconds,
//               i64 surrogate_steps)
//
// where a network is [string activation][u32 layers], per layer w (in × out) and b (1 × out).

#include <string>
#include <string_view>

#include "library/feature_library.hpp"
#include "policy/policy_snapshot.hpp"
#include "session/session_config.hpp"

namespace sindyrl::store {

std::string EncodePolicy(const PolicySnapshot& policy);
// A policy for a session of `config` (agent.kind dyna), checked against it (the network's
// input and output sizes, the sparse policy's library). Error(kInternal) naming `where` when
// the record is damaged or does not fit the session.
PolicyPtr DecodePolicy(std::string_view payload, const SessionConfig& config,
                       const std::string& where);

// The library a dyna session's sparse policy is fitted over (agent.policy.sparse.library over
// the state names, with the session's angle pairs), as FitSparsePolicy builds it.
FeatureLibrary SparsePolicyLibrary(const SessionConfig& config);

}  // namespace sindyrl::store
