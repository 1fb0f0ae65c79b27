#include "bench_transport.hpp"

#include <httplib.h>
#undef _res

namespace sindyrl::bench {

struct BenchClient::Impl {
  Impl(const std::string& host, int port) : client(host, port) {
    client.set_keep_alive(true);
    client.set_tcp_nodelay(true);
    client.set_read_timeout(120, 0);  // a 200,000-row exact refit takes a while
    client.set_write_timeout(30, 0);
  }
  httplib::Client client;
};

namespace {

HttpReply From(const httplib::Result& r) {
  if (!r) return {};
  return {r->status, r->body};
}

}  // namespace

BenchClient::BenchClient(const std::string& host, int port)
    : impl_(std::make_unique<Impl>(host, port)) {}
BenchClient::~BenchClient() = default;

HttpReply BenchClient::Get(const std::string& path) { return From(impl_->client.Get(path)); }

HttpReply BenchClient::Post(const std::string& path, const std::string& json_body) {
  return From(impl_->client.Post(path, json_body, "application/json"));
}

}  // namespace sindyrl::bench
