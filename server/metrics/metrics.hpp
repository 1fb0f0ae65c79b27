#pragma once
// The daemon's counters and the Prometheus text exposition (format 0.0.4) of GET /metrics.
// Labels have bounded values: a route is its pattern ("/v1/sessions/{id}/act"), never the
// raw path; no tenant names or session ids appear (any tenant may scrape).
// Thread-safe; each observation takes one short mutex or an atomic.

#include <atomic>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

#include "http/connection_counters.hpp"

namespace sindyrl {

class SessionRegistry;

// Upper bounds in seconds, from fast act answers to long fits.
inline const std::vector<double> kLatencyBuckets = {
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30};

class Histogram {
 public:
  explicit Histogram(std::vector<double> upper_bounds);
  void Observe(double value);
  struct Snapshot {
    std::vector<double> bounds;
    std::vector<uint64_t> cumulative;  // per bound, then +Inf (== count)
    double sum = 0.0;
    uint64_t count = 0;
  };
  Snapshot Read() const;

 private:
  std::vector<double> bounds_;
  mutable std::mutex mu_;
  std::vector<uint64_t> counts_;  // per bucket (not cumulative), last is +Inf
  double sum_ = 0.0;
  uint64_t count_ = 0;
};

class Metrics {
 public:
  Metrics();

  // One answered request. `route` is a route pattern or "unmatched"; `method` is normalised
  // to the known methods or "other".
  void CountRequest(const std::string& route, const std::string& method, int status,
                    double seconds);
  void CountAuthFailure(bool missing);
  void CountTransitions(int64_t accepted);
  void CountRefit(double fit_seconds);
  ConnectionCounters& connections() { return connections_; }

  // The whole exposition; gauges of sessions and stored transitions are read from `registry`.
  std::string Render(const SessionRegistry& registry) const;

 private:
  void RenderRequests(std::ostringstream& out) const;  // counts and latencies by route
  void RenderLearning(std::ostringstream& out) const;  // transitions accepted, fits
  const double start_time_;
  mutable std::mutex mu_;  // requests_, durations_
  std::map<std::tuple<std::string, std::string, int>, uint64_t> requests_;
  std::map<std::string, std::unique_ptr<Histogram>> durations_;
  std::atomic<uint64_t> auth_missing_{0};
  std::atomic<uint64_t> auth_invalid_{0};
  std::atomic<uint64_t> transitions_accepted_{0};
  std::atomic<uint64_t> refits_{0};
  mutable std::mutex fit_mu_;
  double fit_seconds_ = 0.0;
  ConnectionCounters connections_;
};

// A known method name, or "other" (a label value must not be whatever a client sent).
const char* MethodLabel(const std::string& method);

}  // namespace sindyrl
