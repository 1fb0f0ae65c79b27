#include "events/event_streams.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <thread>

#include "codec/json_read.hpp"
#include "codec/session_json.hpp"
#include "core/error.hpp"

namespace sindyrl {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

// What a reader waits before reconnecting after the stream broke.
constexpr int kRetryMs = 3000;

std::string Dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

// Waits `seconds` in slices, as long as the client and the server are there.
void PauseWhileOpen(StreamSink& sink, double seconds) {
  const Clock::time_point until = Clock::now() + Seconds(seconds);
  while (sink.Open()) {
    const Clock::duration left = until - Clock::now();
    if (left <= Clock::duration::zero()) return;
    std::this_thread::sleep_for(std::min<Clock::duration>(left, kPollSlice));
  }
}

json RefitData(const ModelSnapshot& model, const ActivityState& now, const Session& session) {
  json data = {{"model_version", model.version}, {"refit_at", nullptr}};
  // `now` may be a publish behind the model read after it; then ask again.
  double refit_at = now.model_version == model.version ? now.refit_at : 0;
  if (now.model_version != model.version) {
    const ActivityState later = session.activity().Latest();
    if (later.model_version == model.version) refit_at = later.refit_at;
  }
  if (refit_at > 0) data["refit_at"] = FormatTimestamp(refit_at);
  const json report = ModelSnapshotToJson(model, session.config());
  if (report.contains("fit") && report["fit"].is_object()) {
    for (const auto& [key, value] : report["fit"].items()) data[key] = value;
  }
  return data;
}

// A trained policy's event: what the training reached (the trainer's surrogate return of its
// last iteration, as GET .../policy's training), and its distilled sparse policy.
json PolicyData(const PolicySnapshot& p) {
  const bool trained = !p.history.empty();  // always, for a published policy
  return {
      {"policy_version", p.version},
      {"model_version", p.model_version},
      {"trainer", p.trainer},
      {"surrogate_return",
       trained ? codec::FiniteOrNull(p.history.back().surrogate_return) : json(nullptr)},
      {"policy_return", codec::FiniteOrNull(p.policy_return)},
      {"seconds", trained ? codec::FiniteOrNull(p.history.back().seconds) : json(nullptr)},
      {"sparse_nonzero", p.sparse.empty() ? json(nullptr) : json(p.sparse.nonzero())},
      {"sparse_return", p.sparse.empty() ? json(nullptr) : codec::FiniteOrNull(p.sparse_return)}};
}

}  // namespace

Issue EventStreamOptions::Validate() const {
  if (max_streams < 1) {
    return FieldIssue{"max_streams", "must be at least 1, not " + std::to_string(max_streams),
                      false};
  }
  if (max_streams_per_tenant < 1) {
    return FieldIssue{"max_streams_per_tenant",
                      "must be at least 1, not " + std::to_string(max_streams_per_tenant), false};
  }
  if (!(keep_alive > 0) || !std::isfinite(keep_alive)) {
    return FieldIssue{"keep_alive", "must be positive"};
  }
  if (!(min_interval >= 0) || !std::isfinite(min_interval)) {
    return FieldIssue{"min_interval", "must be zero or positive"};
  }
  return std::nullopt;
}

std::string EventFrames(const std::optional<EventId>& seen, const ActivityState& now,
                        const Session& session, EventId* next) {
  std::string out;
  const SnapshotPtr model = session.current_model();  // at least now.model_version
  const PolicyPtr policy = session.policy();          // at least now.policy_version
  const int64_t version = model ? model->version : 0;
  const int64_t seen_version = seen ? seen->model_version : 0;
  const int64_t seen_policy = seen ? seen->policy_version : 0;
  if (!seen || seen->total_pushed != now.total_pushed) {
    // The id keeps the versions the reader has seen: should it go before the refit frame that
    // follows, it resumes with that frame.
    const json data = {{"buffer_size", now.buffer_size},
                       {"total_pushed", now.total_pushed},
                       {"model_version", version}};
    out += SseEvent(FormatEventId({now.total_pushed, seen_version, seen_policy}), "transitions",
                    Dump(data));
  }
  EventId at{now.total_pushed, seen_version, seen_policy};
  if (model && (!seen || seen->model_version != version)) {
    at.model_version = version;
    out += SseEvent(FormatEventId(at), "refit", Dump(RefitData(*model, now, session)));
  }
  // After the refit: a policy is trained in a model already published.
  if (policy && policy->version != seen_policy) {
    at.policy_version = policy->version;
    out += SseEvent(FormatEventId(at), "policy", Dump(PolicyData(*policy)));
  }
  if (now.closed) out += SseEvent("", "end", R"({"reason":"deleted"})");
  *next = at;
  return out;
}

void RunEventStream(StreamSink& sink, const std::shared_ptr<Session>& session,
                    std::optional<EventId> seen, const EventStreamOptions& options) {
  if (!sink.Write(SseRetry(kRetryMs))) return;
  const SessionActivity& activity = session->activity();
  const Clock::duration keep_alive = Seconds(options.keep_alive);
  Clock::time_point last_frame = Clock::now();
  ActivityState now = activity.Latest();
  while (true) {
    EventId next;
    const std::string frames = EventFrames(seen, now, *session, &next);
    if (!frames.empty()) {
      if (!sink.Write(frames)) return;
      seen = next;
      last_frame = Clock::now();
    }
    if (now.closed) return;
    // Whatever changes meanwhile is read as one state after the pause.
    PauseWhileOpen(sink, options.min_interval);
    const uint64_t sequence = now.sequence;
    while (true) {
      if (!sink.Open()) return;
      const Clock::time_point until = std::min(Clock::now() + kPollSlice, last_frame + keep_alive);
      now = activity.WaitForChange(sequence, until);
      if (now.sequence != sequence) break;
      if (Clock::now() >= last_frame + keep_alive) {
        if (!sink.Write(SseComment("keep-alive"))) return;
        last_frame = Clock::now();
      }
    }
  }
}

EventStreams::EventStreams(SessionFinder find, EventStreamOptions options)
    : find_(std::move(find)), options_(options) {}

int EventStreams::open() const {
  std::lock_guard lock(mu_);
  return open_;
}

int EventStreams::open(const std::string& tenant) const {
  std::lock_guard lock(mu_);
  const auto it = per_tenant_.find(tenant);
  return it == per_tenant_.end() ? 0 : it->second;
}

std::string EventStreams::RenderMetrics() const {
  const int n = open();
  return "# HELP sindyrld_event_streams Event streams (GET /v1/sessions/{id}/events) open now.\n"
         "# TYPE sindyrld_event_streams gauge\n"
         "sindyrld_event_streams " +
         std::to_string(n) +
         "\n"
         "# HELP sindyrld_event_streams_max Event streams the daemon holds at most "
         "(--max-event-streams).\n"
         "# TYPE sindyrld_event_streams_max gauge\n"
         "sindyrld_event_streams_max " +
         std::to_string(options_.max_streams) + "\n";
}

std::shared_ptr<void> EventStreams::Lease(const std::string& tenant) {
  std::lock_guard lock(mu_);
  if (open_ >= options_.max_streams) {
    throw Error(ErrorCode::kResourceExhausted,
                "this daemon holds at most " + std::to_string(options_.max_streams) +
                    " event streams open at once (--max-event-streams); close one or retry later");
  }
  int& mine = per_tenant_[tenant];
  if (mine >= options_.max_streams_per_tenant) {
    throw Error(ErrorCode::kResourceExhausted,
                "this tenant has " + std::to_string(mine) +
                    " event streams open, the most one tenant may hold "
                    "(--max-event-streams-per-tenant); close one or retry later");
  }
  ++mine;
  ++open_;
  // Released when the answer holding it goes: after its stream ended, or unsent.
  return std::shared_ptr<void>(nullptr, [this, tenant](void*) { Release(tenant); });
}

void EventStreams::Release(const std::string& tenant) {
  std::lock_guard lock(mu_);
  --open_;
  if (--per_tenant_[tenant] <= 0) per_tenant_.erase(tenant);
}

HttpResponse EventStreams::Open(const std::string& tenant, const std::string& id,
                                const std::optional<std::string>& last_event_id) {
  std::shared_ptr<Session> session = find_(tenant, id);
  std::optional<EventId> seen;
  if (last_event_id) {
    seen = ParseEventId(*last_event_id);
    if (!seen) {
      ThrowInvalid("Last-Event-ID '" + Shown(*last_event_id, 40) +
                   "' is not an id this stream sends (TRANSITIONS:VERSION, e.g. 1200:14)");
    }
  }
  std::shared_ptr<void> lease = Lease(tenant);
  HttpResponse r;
  r.content_type = "text/event-stream";
  // Every frame as it is written: no cache, and no buffering in a proxy (nginx reads this).
  r.headers.emplace_back("Cache-Control", "no-store");
  r.headers.emplace_back("X-Accel-Buffering", "no");
  const EventStreamOptions options = options_;
  r.stream = [session = std::move(session), seen, options, lease = std::move(lease)](
                 StreamSink& sink) { RunEventStream(sink, session, seen, options); };
  return r;
}

}  // namespace sindyrl
