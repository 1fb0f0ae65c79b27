#pragma once
// GET /v1/sessions/{id}/events: a session's changes as server-sent events, through the HTTP
// layer's streamed response (HttpResponse::stream). The session reports changes through its
// SessionActivity (common/session); this turns them into frames:
//
//   retry: 3000                                   (once, first)
//   id: 1200:13  event: transitions  data: {"buffer_size", "total_pushed", "model_version"}
//   id: 1200:14  event: refit        data: {"model_version", "refit_at", and the model's fit:
//                                           "at_transition", "samples", "rmse", "nonzero", ...}
//   id: 1200:14:3 event: policy      data: {"policy_version", "model_version", "trainer",
//                                           "surrogate_return", "policy_return", "seconds",
//                                           "sparse_nonzero", "sparse_return"} (dyna; null
//                                           for a return that is not finite, or no sparse policy)
//   : keep-alive                                  (after keep_alive seconds without a frame)
//   event: end   data: {"reason": "deleted"}      (the session was deleted; the stream ends)
//
// A reader gets the latest state, never a queue: changes while it reads or while the stream
// waits out min_interval coalesce into one transitions event (the latest counts) and at most
// one refit event (the latest model; GET .../model/history has the ones between), and at most
// one policy event (the latest policy). The first frames are the current state (transitions,
// refit once there is a model, policy once there is one), or, with
// Last-Event-ID, only what changed since that id. Each stream holds its connection's thread
// (not a --threads slot) until it ends: the client goes, the session is deleted or the daemon
// stops (within kPollSlice); hence the caps.

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "core/error.hpp"
#include "events/sse.hpp"
#include "http/http_message.hpp"
#include "session/session.hpp"

namespace sindyrl {

struct EventStreamOptions {
  int max_streams = 64;             // open at once in the daemon (--max-event-streams)
  int max_streams_per_tenant = 16;  // per tenant (--max-event-streams-per-tenant)
  double keep_alive = 5.0;          // seconds without a frame before a comment is sent
  double min_interval = 0.1;        // seconds between two rounds of events (coalescing)
  Issue Validate() const;           // the first field that is wrong ("max_streams"), or nothing
};

// How often a waiting stream looks whether its client or the daemon has gone.
inline constexpr std::chrono::milliseconds kPollSlice{100};

// The frames that bring a reader from `seen` (nullopt: it has seen nothing) to `now` and the
// session's current model, and *next: the id it is then at. Empty when nothing changed. Ends
// with the end event when `now.closed`. A dyna session's policy event comes when the current
// policy is not the one `seen` names (its id carries the policy version).
std::string EventFrames(const std::optional<EventId>& seen, const ActivityState& now,
                        const Session& session, EventId* next);

// Streams `session`'s events into `sink` until the client or the server goes or the session is
// closed. `seen`: the reader's Last-Event-ID.
void RunEventStream(StreamSink& sink, const std::shared_ptr<Session>& session,
                    std::optional<EventId> seen, const EventStreamOptions& options);

// The session `id` of `tenant`; throws Error(kNotFound) as every session route does.
using SessionFinder =
    std::function<std::shared_ptr<Session>(const std::string& tenant, const std::string& id)>;

class EventStreams {
 public:
  EventStreams(SessionFinder find, EventStreamOptions options);

  // The streamed answer to GET .../events of session `id` for `tenant`; it must not outlive
  // this object (the router has refused any query parameter: the route takes none). Throws
  // Error: kNotFound (from the finder), kInvalidArgument (a Last-Event-ID this daemon cannot
  // have sent), kResourceExhausted (a cap is reached; the message names its flag).
  HttpResponse Open(const std::string& tenant, const std::string& id,
                    const std::optional<std::string>& last_event_id);

  int open() const;                           // streams open now
  int open(const std::string& tenant) const;  // of one tenant
  // The Prometheus lines of the streams open now and the caps (appended to GET /metrics).
  std::string RenderMetrics() const;
  const EventStreamOptions& options() const { return options_; }

 private:
  std::shared_ptr<void> Lease(const std::string& tenant);  // throws at a cap
  void Release(const std::string& tenant);

  SessionFinder find_;
  EventStreamOptions options_;
  mutable std::mutex mu_;
  int open_ = 0;
  std::map<std::string, int> per_tenant_;
};

}  // namespace sindyrl
