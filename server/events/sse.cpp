#include "events/sse.hpp"

namespace sindyrl {
namespace {

std::optional<int64_t> ParseCount(std::string_view text) {
  if (text.empty() || text.size() > 18) return std::nullopt;
  int64_t value = 0;
  for (const char c : text) {
    if (c < '0' || c > '9') return std::nullopt;
    value = value * 10 + (c - '0');
  }
  return value;
}

}  // namespace

std::string FormatEventId(const EventId& id) {
  std::string out = std::to_string(id.total_pushed) + ":" + std::to_string(id.model_version);
  if (id.policy_version > 0) out += ":" + std::to_string(id.policy_version);
  return out;
}

std::optional<EventId> ParseEventId(std::string_view text) {
  const size_t colon = text.find(':');
  if (colon == std::string_view::npos) return std::nullopt;
  std::string_view rest = text.substr(colon + 1);
  const size_t second = rest.find(':');
  const std::optional<int64_t> total = ParseCount(text.substr(0, colon));
  const std::optional<int64_t> version = ParseCount(rest.substr(0, second));
  if (!total || !version) return std::nullopt;
  EventId id{*total, *version};
  if (second != std::string_view::npos) {
    const std::optional<int64_t> policy = ParseCount(rest.substr(second + 1));
    if (!policy) return std::nullopt;
    id.policy_version = *policy;
  }
  return id;
}

std::string SseEvent(std::string_view id, std::string_view event, std::string_view data) {
  std::string out;
  if (!id.empty()) {
    out += "id: ";
    out += id;
    out += '\n';
  }
  if (!event.empty()) {
    out += "event: ";
    out += event;
    out += '\n';
  }
  // A line ends at CRLF, LF or CR, as a reader splits them.
  size_t pos = 0;
  while (true) {
    const size_t end = data.find_first_of("\r\n", pos);
    out += "data: ";
    out += data.substr(pos, end == std::string_view::npos ? std::string_view::npos : end - pos);
    out += '\n';
    if (end == std::string_view::npos) break;
    pos = end + (data[end] == '\r' && end + 1 < data.size() && data[end + 1] == '\n' ? 2 : 1);
  }
  out += '\n';
  return out;
}

std::string SseComment(std::string_view text) {
  std::string out = ":";
  if (!text.empty()) {
    out += ' ';
    for (const char c : text) out += (c == '\r' || c == '\n') ? ' ' : c;
  }
  out += "\n\n";
  return out;
}

std::string SseRetry(int milliseconds) { return "retry: " + std::to_string(milliseconds) + "\n\n"; }

}  // namespace sindyrl
