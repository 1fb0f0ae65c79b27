#pragma once
// What a session did lately, for whoever watches it (the daemon's event streams, its session
// list): transitions stored and models published, which wake waiters, and the time its
// actions took, which does not. No HTTP here.
//
// Coalescing: a watcher reads the latest state, never a queue of changes. A watcher that
// looks once a second after ten pushes sees one state with the tenth push's buffer size; the
// session never waits for a watcher. Writers hold the lock only to copy a few numbers, and
// watchers hold it only to copy them out, so a slow watcher cannot slow the data path.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace sindyrl {

struct ActivityState {
  uint64_t sequence = 0;      // +1 for every change below; equal sequences: equal states
  int64_t total_pushed = 0;   // transitions ever stored
  int64_t buffer_size = 0;    // transitions held now
  int64_t model_version = 0;  // of the current model; 0: none
  // Wall-clock seconds since the epoch when this process published the current model; 0:
  // not in this process's lifetime (none yet, or restored from disk).
  double refit_at = 0;
  int64_t policy_version = 0;  // dyna: of the newest trained policy; 0: none
  bool closed = false;         // the session was deleted: no change follows
};

// Times of the session's recent actions (act and step), in seconds.
struct ActLatency {
  int64_t count = 0;      // actions ever timed
  double last = 0;        // the latest one
  double recent = 0;      // mean of the latest SessionActivity::kRecentActs (fewer at first)
  double recent_max = 0;  // the largest of those
};

class SessionActivity {
 public:
  static constexpr int kRecentActs = 64;

  // Writers. The session calls these under its data lock; they never block on a watcher.
  void TransitionsStored(int64_t total_pushed, int64_t buffer_size);
  void ModelPublished(int64_t version);
  void PolicyPublished(int64_t version);  // dyna; may come from the learner's thread
  // A restored session's counters (before it is shared): not a change, sequence stays.
  void Restored(int64_t total_pushed, int64_t buffer_size, int64_t model_version,
                int64_t policy_version = 0);
  // The session is gone: waiters wake and see `closed`.
  void Close();
  // One action took `seconds`. Wakes nobody.
  void ActTimed(double seconds);

  ActivityState Latest() const;
  // The latest state once its sequence differs from `seen`, or at `until` whatever it is.
  ActivityState WaitForChange(uint64_t seen, std::chrono::steady_clock::time_point until) const;
  ActLatency act_latency() const;

 private:
  void Changed();  // requires mu_

  mutable std::mutex mu_;
  mutable std::condition_variable changed_;
  ActivityState state_;
  int64_t acts_ = 0;
  double recent_[kRecentActs] = {};  // ring: act i is at i % kRecentActs
};

}  // namespace sindyrl
