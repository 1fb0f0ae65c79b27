#include "session/session_activity.hpp"

#include <algorithm>

namespace sindyrl {

void SessionActivity::Changed() {
  ++state_.sequence;
  changed_.notify_all();
}

void SessionActivity::TransitionsStored(int64_t total_pushed, int64_t buffer_size) {
  std::lock_guard lock(mu_);
  state_.total_pushed = total_pushed;
  state_.buffer_size = buffer_size;
  Changed();
}

void SessionActivity::ModelPublished(int64_t version) {
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  std::lock_guard lock(mu_);
  state_.model_version = version;
  state_.refit_at = now;
  Changed();
}

void SessionActivity::PolicyPublished(int64_t version) {
  std::lock_guard lock(mu_);
  state_.policy_version = version;
  Changed();
}

void SessionActivity::Restored(int64_t total_pushed, int64_t buffer_size, int64_t model_version,
                               int64_t policy_version) {
  std::lock_guard lock(mu_);
  state_.total_pushed = total_pushed;
  state_.buffer_size = buffer_size;
  state_.model_version = model_version;
  state_.policy_version = policy_version;
}

void SessionActivity::Close() {
  std::lock_guard lock(mu_);
  if (state_.closed) return;
  state_.closed = true;
  Changed();
}

void SessionActivity::ActTimed(double seconds) {
  std::lock_guard lock(mu_);
  recent_[acts_ % kRecentActs] = seconds;
  ++acts_;
}

ActivityState SessionActivity::Latest() const {
  std::lock_guard lock(mu_);
  return state_;
}

ActivityState SessionActivity::WaitForChange(uint64_t seen,
                                             std::chrono::steady_clock::time_point until) const {
  std::unique_lock lock(mu_);
  changed_.wait_until(lock, until, [&] { return state_.sequence != seen; });
  return state_;
}

ActLatency SessionActivity::act_latency() const {
  std::lock_guard lock(mu_);
  ActLatency out;
  out.count = acts_;
  if (acts_ == 0) return out;
  out.last = recent_[(acts_ - 1) % kRecentActs];
  const int64_t n = std::min<int64_t>(acts_, kRecentActs);
  double sum = 0;
  for (int64_t i = 0; i < n; ++i) {
    sum += recent_[i];
    out.recent_max = std::max(out.recent_max, recent_[i]);
  }
  out.recent = sum / static_cast<double>(n);
  return out;
}

}  // namespace sindyrl
