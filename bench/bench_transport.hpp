#pragma once
// The HTTP benchmark's transport: one keep-alive loopback connection with TCP_NODELAY (without
// it each small request waits ~40 ms on Nagle and delayed ACKs: docs/design.md, "Dependency
// pitfalls"), raw bodies in and out, so the client spends as little of the two cores as it
// can. Only bench_transport.cpp includes httplib.h (its <resolv.h> defines a macro `_res`
// that breaks Eigen). Not thread-safe: one per thread.

#include <memory>
#include <string>

namespace sindyrl::bench {

struct HttpReply {
  int status = 0;  // 0: no answer (connection error)
  std::string body;
};

class BenchClient {
 public:
  BenchClient(const std::string& host, int port);
  ~BenchClient();
  BenchClient(const BenchClient&) = delete;
  BenchClient& operator=(const BenchClient&) = delete;

  HttpReply Get(const std::string& path);
  HttpReply Post(const std::string& path, const std::string& json_body);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sindyrl::bench
