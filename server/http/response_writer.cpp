#include "http/response_writer.hpp"

#include <cmath>
#include <ctime>

#include "spdlog/fmt/fmt.h"

namespace sindyrl {
namespace {

void AppendField(std::string& out, std::string_view name, std::string_view value) {
  out.append(name);
  out.append(": ");
  for (const char c : value) out.push_back(c == '\r' || c == '\n' ? ' ' : c);
  out.append("\r\n");
}

}  // namespace

std::string HttpDate() {
  static constexpr const char* kDays[] = {"Sun", "Mon", "Tue", "Wed", "Thu", "Fri", "Sat"};
  static constexpr const char* kMonths[] = {"Jan", "Feb", "Mar", "Apr", "May", "Jun",
                                            "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};
  const std::time_t now = std::time(nullptr);
  std::tm t{};
  gmtime_r(&now, &t);
  return fmt::format("{}, {:02d} {} {} {:02d}:{:02d}:{:02d} GMT", kDays[t.tm_wday], t.tm_mday,
                     kMonths[t.tm_mon], t.tm_year + 1900, t.tm_hour, t.tm_min, t.tm_sec);
}

std::string FormatResponseHead(const HttpResponse& r, const ResponseFraming& f) {
  std::string out = fmt::format("HTTP/1.1 {} {}\r\n", r.status, ReasonPhrase(r.status));
  if (!f.date.empty()) AppendField(out, "Date", f.date);
  if (!r.content_type.empty()) AppendField(out, "Content-Type", r.content_type);
  if (r.stream) {
    if (f.minor_version >= 1) AppendField(out, "Transfer-Encoding", "chunked");
  } else if (r.status != 204 && r.status >= 200) {
    AppendField(out, "Content-Length", std::to_string(r.body.size()));
  }
  if (f.keep_alive) {
    if (f.minor_version == 0) AppendField(out, "Connection", "keep-alive");
    AppendField(
        out, "Keep-Alive",
        fmt::format("timeout={}, max={}", static_cast<long long>(std::ceil(f.keep_alive_timeout)),
                    f.keep_alive_left));
  } else {
    AppendField(out, "Connection", "close");
  }
  for (const auto& [name, value] : r.headers) AppendField(out, name, value);
  out.append("\r\n");
  return out;
}

std::string Chunk(std::string_view data) {
  if (data.empty()) return "";
  std::string out = fmt::format("{:x}\r\n", data.size());
  out.append(data);
  out.append("\r\n");
  return out;
}

bool FramedSink::Write(std::string_view data) {
  if (!ok_ || !open_()) return ok_ = false;
  if (data.empty()) return true;
  if (chunked_) {
    const std::string chunk = Chunk(data);
    ok_ = write_(chunk);
  } else {
    ok_ = write_(data);
  }
  return ok_;
}

bool FramedSink::Finish() {
  if (!ok_) return false;
  if (chunked_) ok_ = write_(kLastChunk);
  return ok_;
}

}  // namespace sindyrl
