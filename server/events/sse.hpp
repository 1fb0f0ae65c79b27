#pragma once
// Server-sent events (the WHATWG HTML "text/event-stream" format): frames and the ids of
// GET /v1/sessions/{id}/events. No sockets here.
//
// An event's id is the state it brings the reader to, "TOTAL:VERSION" (transitions ever
// stored, current model version), "TOTAL:VERSION:POLICY" once a dyna session has a trained
// policy (its version), not a counter: a reader that reconnects with
// Last-Event-ID gets exactly what changed since, whether the daemon restarted (with
// --data-dir both numbers survive) or not, and no per-stream history has to be kept.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace sindyrl {

struct EventId {
  int64_t total_pushed = 0;
  int64_t model_version = 0;
  int64_t policy_version = 0;  // 0: none (and the id has two parts)
  bool operator==(const EventId&) const = default;
};

// "1200:14", "1200:14:3".
std::string FormatEventId(const EventId& id);
// The id of FormatEventId, or nullopt for anything else (sign, spaces, overflow included).
std::optional<EventId> ParseEventId(std::string_view text);

// One event: "id: ID\nevent: NAME\ndata: LINE\n...\n\n". Each line of `data` gets a data
// field of its own (a reader joins them with "\n"); an empty `id` or `event` is left out. The
// caller keeps CR and LF out of `id` and `event` (a reader would split the field there).
std::string SseEvent(std::string_view id, std::string_view event, std::string_view data);
// ": TEXT\n\n", which readers ignore: keeps proxies and the client's idle timers from closing
// a quiet stream, and shows the server a client that has gone (the write fails).
std::string SseComment(std::string_view text);
// "retry: MS\n\n": how long a reader waits before it reconnects.
std::string SseRetry(int milliseconds);

}  // namespace sindyrl
