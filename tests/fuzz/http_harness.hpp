#pragma once
// The fuzz harness over the daemon's HTTP request parser (server/http/request_parser.hpp) and
// the router's path matching: raw bytes as a client would send them. Shared by the libFuzzer
// target fuzz_http (clang) and the replay driver (every build).
//
// An input is a mode byte, then the bytes of a connection. The bytes are parsed as pipelined
// requests (at most kMaxMessages) twice: in one piece, and in pieces of (mode % 13) + 1 bytes.
// A finding (besides a sanitizer report): the two parses disagree in anything (statuses,
// bytes consumed, errors, any field of a request), or a parsed request breaks what the
// parser promises (a routed method, a path of printable ASCII starting with '/', HTTP/1.0 or
// 1.1, a body of exactly Content-Length bytes, an error status of 400, 414 or 431 with a
// message).

#include <cstddef>
#include <cstdint>

namespace sindyrl_fuzz {

inline constexpr int kMaxMessages = 8;

void RunOneHttp(const uint8_t* data, size_t size);

}  // namespace sindyrl_fuzz
