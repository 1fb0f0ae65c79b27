#pragma once
// Progress of concurrent runs on stderr: on a terminal one live line per running experiment
// (experiment, seed, step, steps/s, time left), redrawn in place; otherwise plain log lines.

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace sindyrl {

class ProgressBoard {
 public:
  // live: redraw in place (a terminal); else log the start, every 10 s, and the end of a run.
  ProgressBoard(std::FILE* out, bool live);
  ~ProgressBoard();
  ProgressBoard(const ProgressBoard&) = delete;
  ProgressBoard& operator=(const ProgressBoard&) = delete;

  int Begin(const std::string& label, int total);
  void Update(int slot, int done);
  void End(int slot, const std::string& outcome);
  // A permanent line (above the live lines).
  void Log(const std::string& line);

  static bool IsTerminal(std::FILE* out);

 private:
  struct Slot {
    std::string label;
    int total = 0, done = 0;
    std::chrono::steady_clock::time_point start, last_log;
  };
  std::string Line(const Slot& s) const;
  void RedrawLocked();
  void PrintLocked(const std::string& line);  // requires mu_
  void Ticker();

  std::FILE* out_;
  bool live_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  int next_ = 0;
  int drawn_ = 0;  // live lines on screen
  std::map<int, Slot> slots_;
  std::thread ticker_;
};

}  // namespace sindyrl
