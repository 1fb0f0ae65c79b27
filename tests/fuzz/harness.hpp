#pragma once
// The fuzz harness over the v1 API: what the daemon runs for a request (the request line and
// body framed by its RequestParser, then its Router: route match, ParseJsonBody, the Api
// method, the error mapping) without the sockets, on a registry of sessions of every kind.
// Shared by the libFuzzer target (fuzz_api.cpp, clang) and the replay driver (replay.cpp,
// every build).
//
// An input is up to kMaxRequests requests separated by a line "%%". Each request is a line
// "METHOD PATH [as=TENANT]" then the body (the rest, up to the separator). In PATH, "{N}"
// (N = 0..9) is fixture session N's id and "{new}" the session the last successful
// POST /v1/sessions of this input created. Example:
//
//   POST /v1/sessions/{0}/act
//   {"x": [1, 0, 0], "return_plan": true}
//
// A finding (anything the router answers 500, an exception a parser throws that is neither
// sindyrl::Error nor InvalidJson, a failed request that changed its session) prints the
// request and aborts, as do the sanitizers for memory and undefined-behaviour errors.

#include <cstddef>
#include <cstdint>

namespace sindyrl_fuzz {

inline constexpr int kMaxRequests = 8;

// Runs one input. Fixture sessions a previous input touched are rebuilt first, so every input
// starts from the same state (a finding replays alone); sessions an input created are removed
// after it.
void RunOne(const uint8_t* data, size_t size);

}  // namespace sindyrl_fuzz
