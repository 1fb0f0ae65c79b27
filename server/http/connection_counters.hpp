#pragma once
// What the connection server counts (server/http/http_server.cpp, connection.cpp). The
// application owns the counters and reads them (GET /metrics renders them,
// metrics/metrics.hpp); the server only adds to them.

#include <atomic>
#include <cstdint>

namespace sindyrl {

struct ConnectionCounters {
  std::atomic<int64_t> open{0};
  std::atomic<uint64_t> accepted{0};
  std::atomic<uint64_t> refused{0};              // over --max-connections: 503
  std::atomic<uint64_t> refused_per_address{0};  // over --max-connections-per-address: 503
  std::atomic<uint64_t> bad_requests{0};         // closed after a framing error (400/414/431)
  std::atomic<uint64_t> request_timeouts{0};     // a request not in within --read-timeout
  std::atomic<uint64_t> idle_timeouts{0};        // idle past --keep-alive-timeout
  std::atomic<uint64_t> evicted{0};              // idle connections closed early under pressure
};

}  // namespace sindyrl
