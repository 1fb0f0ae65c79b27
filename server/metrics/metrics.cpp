#include "metrics/metrics.hpp"

#include <chrono>
#include <cmath>
#include <sstream>

#include "registry/session_registry.hpp"
#include "spdlog/fmt/fmt.h"
#include "store/storage_failures.hpp"

namespace sindyrl {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// A float as Prometheus reads it (Go's ParseFloat): shortest round trip, +Inf/-Inf/NaN.
std::string Number(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  return fmt::format("{}", v);
}

std::string Escape(const std::string& value) {
  std::string out;
  for (const char c : value) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '"') {
      out += "\\\"";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

void Header(std::ostringstream& out, const char* name, const char* type, const char* help) {
  out << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
}

void Sample(std::ostringstream& out, const char* name, const std::string& labels, double value) {
  out << name;
  if (!labels.empty()) out << '{' << labels << '}';
  out << ' ' << Number(value) << '\n';
}

// Gauges of the registry, read now.
void RenderRegistryGauges(std::ostringstream& out, const SessionRegistry& registry) {
  size_t sessions = 0;
  int64_t stored = 0;
  for (const auto& [tenant, session] : registry.ListAll()) {
    ++sessions;
    stored += session->buffer_size();
  }
  Header(out, "sindyrld_sessions", "gauge", "Sessions held, all tenants together.");
  Sample(out, "sindyrld_sessions", "", static_cast<double>(sessions));
  Header(out, "sindyrld_transitions_stored", "gauge",
         "Transitions held in the sessions' replay buffers, all sessions together.");
  Sample(out, "sindyrld_transitions_stored", "", static_cast<double>(stored));
}

void RenderStorageFailures(std::ostringstream& out) {
  Header(out, "sindyrld_storage_failures_total", "counter",
         "Writes or syncs to --data-dir that failed, by what the store was doing (append: a "
         "request's record, answered 507; flush: a --fsync batch sync; snapshot; create; "
         "delete).");
  const auto storage = store::StorageFailureCounts();
  for (int i = 0; i < store::kStorageOperations; ++i) {
    Sample(out, "sindyrld_storage_failures_total",
           std::string("operation=\"") +
               store::StorageOperationName(static_cast<store::StorageOperation>(i)) + "\"",
           static_cast<double>(storage[static_cast<size_t>(i)]));
  }
}

void RenderConnections(std::ostringstream& out, const ConnectionCounters& c) {
  Header(out, "sindyrld_connections_open", "gauge", "Open client connections.");
  Sample(out, "sindyrld_connections_open", "", static_cast<double>(c.open.load()));
  Header(out, "sindyrld_connections_accepted_total", "counter", "Connections accepted and served.");
  Sample(out, "sindyrld_connections_accepted_total", "", static_cast<double>(c.accepted.load()));
  Header(out, "sindyrld_connections_refused_total", "counter",
         "Connections answered 503 at once because --max-connections were open.");
  Sample(out, "sindyrld_connections_refused_total", "", static_cast<double>(c.refused.load()));
  Header(out, "sindyrld_connections_refused_per_address_total", "counter",
         "Connections answered 503 at once because their address had "
         "--max-connections-per-address open.");
  Sample(out, "sindyrld_connections_refused_per_address_total", "",
         static_cast<double>(c.refused_per_address.load()));
  Header(out, "sindyrld_connections_closed_total", "counter",
         "Connections the daemon closed early, by reason.");
  Sample(out, "sindyrld_connections_closed_total", "reason=\"request_timeout\"",
         static_cast<double>(c.request_timeouts.load()));
  Sample(out, "sindyrld_connections_closed_total", "reason=\"idle_timeout\"",
         static_cast<double>(c.idle_timeouts.load()));
  Sample(out, "sindyrld_connections_closed_total", "reason=\"evicted\"",
         static_cast<double>(c.evicted.load()));
  Sample(out, "sindyrld_connections_closed_total", "reason=\"bad_request\"",
         static_cast<double>(c.bad_requests.load()));
}

}  // namespace

const char* MethodLabel(const std::string& method) {
  for (const char* known : {"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"}) {
    if (method == known) return known;
  }
  return "other";
}

Histogram::Histogram(std::vector<double> upper_bounds)
    : bounds_(std::move(upper_bounds)), counts_(bounds_.size() + 1, 0) {}

void Histogram::Observe(double value) {
  size_t i = 0;
  while (i < bounds_.size() && value > bounds_[i]) ++i;
  std::lock_guard lock(mu_);
  ++counts_[i];
  sum_ += value;
  ++count_;
}

Histogram::Snapshot Histogram::Read() const {
  Snapshot s;
  s.bounds = bounds_;
  std::lock_guard lock(mu_);
  uint64_t running = 0;
  for (const uint64_t c : counts_) {
    running += c;
    s.cumulative.push_back(running);
  }
  s.sum = sum_;
  s.count = count_;
  return s;
}

Metrics::Metrics() : start_time_(Now()) {}

void Metrics::CountRequest(const std::string& route, const std::string& method, int status,
                           double seconds) {
  std::lock_guard lock(mu_);
  ++requests_[{route, MethodLabel(method), status}];
  auto& h = durations_[route];
  if (!h) h = std::make_unique<Histogram>(kLatencyBuckets);
  h->Observe(seconds);
}

void Metrics::CountAuthFailure(bool missing) { ++(missing ? auth_missing_ : auth_invalid_); }

void Metrics::CountTransitions(int64_t accepted) {
  if (accepted > 0) transitions_accepted_ += static_cast<uint64_t>(accepted);
}

void Metrics::CountRefit(double fit_seconds) {
  ++refits_;
  if (std::isfinite(fit_seconds) && fit_seconds > 0) {
    std::lock_guard lock(fit_mu_);
    fit_seconds_ += fit_seconds;
  }
}

std::string Metrics::Render(const SessionRegistry& registry) const {
  std::ostringstream out;
  Header(out, "sindyrld_build_info", "gauge", "The daemon's version and API, as labels.");
  Sample(out, "sindyrld_build_info", "version=\"" + Escape(SINDYRL_VERSION) + "\",api=\"v1\"", 1);
  Header(out, "sindyrld_start_time_seconds", "gauge", "When the daemon started, Unix time.");
  Sample(out, "sindyrld_start_time_seconds", "", start_time_);
  RenderRequests(out);
  Header(out, "sindyrld_auth_failures_total", "counter",
         "Requests refused with 401: no bearer token, or one that matches no tenant.");
  Sample(out, "sindyrld_auth_failures_total", "reason=\"missing\"",
         static_cast<double>(auth_missing_.load()));
  Sample(out, "sindyrld_auth_failures_total", "reason=\"invalid\"",
         static_cast<double>(auth_invalid_.load()));
  RenderRegistryGauges(out, registry);
  RenderLearning(out);
  RenderStorageFailures(out);
  RenderConnections(out, connections_);
  return out.str();
}

void Metrics::RenderRequests(std::ostringstream& out) const {
  // Copies under the lock, formatting outside it.
  std::map<std::tuple<std::string, std::string, int>, uint64_t> requests;
  std::vector<std::pair<std::string, Histogram::Snapshot>> durations;
  {
    std::lock_guard lock(mu_);
    requests = requests_;
    for (const auto& [route, h] : durations_) durations.emplace_back(route, h->Read());
  }
  Header(out, "sindyrld_requests_total", "counter",
         "Answered HTTP requests by route pattern, method and status.");
  for (const auto& [key, n] : requests) {
    const auto& [route, method, status] = key;
    Sample(out, "sindyrld_requests_total",
           "route=\"" + Escape(route) + "\",method=\"" + method + "\",status=\"" +
               std::to_string(status) + "\"",
           static_cast<double>(n));
  }
  Header(out, "sindyrld_request_duration_seconds", "histogram",
         "Time from a request's headers to its answer, by route pattern.");
  for (const auto& [route, s] : durations) {
    const std::string label = "route=\"" + Escape(route) + "\"";
    for (size_t i = 0; i < s.bounds.size(); ++i) {
      Sample(out, "sindyrld_request_duration_seconds_bucket",
             label + ",le=\"" + Number(s.bounds[i]) + "\"", static_cast<double>(s.cumulative[i]));
    }
    Sample(out, "sindyrld_request_duration_seconds_bucket", label + ",le=\"+Inf\"",
           static_cast<double>(s.count));
    Sample(out, "sindyrld_request_duration_seconds_sum", label, s.sum);
    Sample(out, "sindyrld_request_duration_seconds_count", label, static_cast<double>(s.count));
  }
}

void Metrics::RenderLearning(std::ostringstream& out) const {
  Header(out, "sindyrld_transitions_accepted_total", "counter",
         "Transitions accepted by transitions and step requests.");
  Sample(out, "sindyrld_transitions_accepted_total", "",
         static_cast<double>(transitions_accepted_.load()));
  Header(out, "sindyrld_refits_total", "counter",
         "Model fits: automatic ones triggered by new transitions and POST .../refit.");
  Sample(out, "sindyrld_refits_total", "", static_cast<double>(refits_.load()));
  double fit_seconds = 0.0;
  {
    std::lock_guard lock(fit_mu_);
    fit_seconds = fit_seconds_;
  }
  Header(out, "sindyrld_fit_seconds_total", "counter",
         "Wall time spent in those fits, as each fit reports it.");
  Sample(out, "sindyrld_fit_seconds_total", "", fit_seconds);
}

}  // namespace sindyrl
