#include "progress.hpp"

#include <unistd.h>

#include <cmath>

namespace sindyrl {

namespace {

std::string Duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  char buf[32];
  if (seconds < 10) {
    std::snprintf(buf, sizeof buf, "%.1fs", seconds);
    return buf;
  }
  const long s = std::lround(seconds);
  if (s >= 60) {
    std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lds", s);
  }
  return buf;
}

}  // namespace

bool ProgressBoard::IsTerminal(std::FILE* out) { return ::isatty(::fileno(out)) == 1; }

ProgressBoard::ProgressBoard(std::FILE* out, bool live) : out_(out), live_(live) {
  if (live_) ticker_ = std::thread([this] { Ticker(); });
}

ProgressBoard::~ProgressBoard() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (ticker_.joinable()) ticker_.join();
  std::lock_guard<std::mutex> lock(mu_);
  if (live_) {
    slots_.clear();
    RedrawLocked();
  }
}

std::string ProgressBoard::Line(const Slot& s) const {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - s.start).count();
  const double rate = elapsed > 0 ? s.done / elapsed : 0.0;
  const double left = rate > 0 ? (s.total - s.done) / rate : NAN;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-34s step %5d/%-5d %7.1f steps/s  %s left", s.label.c_str(),
                s.done, s.total, rate, Duration(left).c_str());
  return buf;
}

void ProgressBoard::RedrawLocked() {
  for (int i = 0; i < drawn_; ++i) std::fputs("\x1b[1A\x1b[2K", out_);
  drawn_ = 0;
  for (const auto& [id, s] : slots_) {
    std::fprintf(out_, "%s\n", Line(s).c_str());
    ++drawn_;
  }
  std::fflush(out_);
}

void ProgressBoard::Ticker() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    cv_.wait_for(lock, std::chrono::milliseconds(250));
    if (!stop_) RedrawLocked();
  }
}

int ProgressBoard::Begin(const std::string& label, int total) {
  std::lock_guard<std::mutex> lock(mu_);
  const int id = next_++;
  const auto now = std::chrono::steady_clock::now();
  slots_[id] = Slot{label, total, 0, now, now};
  if (!live_) {
    std::fprintf(out_, "start  %s (%d steps)\n", label.c_str(), total);
    std::fflush(out_);
  }
  return id;
}

void ProgressBoard::Update(int slot, int done) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = slots_.find(slot);
  if (it == slots_.end()) return;
  Slot& s = it->second;
  s.done = done;
  // Plain logs: a progress line at most every 10 s per run, so short runs log only start/end.
  const auto now = std::chrono::steady_clock::now();
  if (!live_ && done < s.total && now - s.last_log >= std::chrono::seconds(10)) {
    s.last_log = now;
    std::fprintf(out_, "       %s\n", Line(s).c_str());
    std::fflush(out_);
  }
}

void ProgressBoard::End(int slot, const std::string& outcome) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = slots_.find(slot);
  if (it == slots_.end()) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - it->second.start).count();
  const std::string line =
      "done   " + it->second.label + " in " + Duration(elapsed) + ": " + outcome;
  slots_.erase(it);
  PrintLocked(line);
}

// Prints a permanent line: above the live lines on a terminal (erased and redrawn below it).
void ProgressBoard::PrintLocked(const std::string& line) {
  if (live_) {
    for (int i = 0; i < drawn_; ++i) std::fputs("\x1b[1A\x1b[2K", out_);
    drawn_ = 0;
    std::fprintf(out_, "%s\n", line.c_str());
    RedrawLocked();
  } else {
    std::fprintf(out_, "%s\n", line.c_str());
    std::fflush(out_);
  }
}

void ProgressBoard::Log(const std::string& line) {
  std::lock_guard<std::mutex> lock(mu_);
  PrintLocked(line);
}

}  // namespace sindyrl
