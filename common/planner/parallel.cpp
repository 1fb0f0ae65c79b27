#include "planner/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define SINDYRL_PAUSE() _mm_pause()
#else
#define SINDYRL_PAUSE() std::this_thread::yield()
#endif

namespace sindyrl {
namespace {

// How long a helper keeps spinning for the next job before it sleeps.
constexpr std::chrono::microseconds kSpin{50};

struct Job {
  const std::function<void(int, int)>* fn = nullptr;
  int n = 0;
  int helpers = 0;  // helper slots 1 … helpers may join
  std::atomic<int> next{0};
  std::atomic<int> finished{0};
  std::atomic<bool> failed{false};
  std::mutex error_mu;
  std::exception_ptr error;

  void Work(int slot) {
    for (int i = next.fetch_add(1); i < n; i = next.fetch_add(1)) {
      if (!failed.load(std::memory_order_relaxed)) {
        try {
          (*fn)(i, slot);
        } catch (...) {
          std::lock_guard<std::mutex> lock(error_mu);
          if (!error) error = std::current_exception();
          failed = true;
        }
      }
      finished.fetch_add(1);
    }
  }
};

class Pool {
 public:
  Pool() {
    const unsigned cores = std::thread::hardware_concurrency();
    const int helpers = std::clamp(static_cast<int>(cores) - 1, 0, kMaxParallelSlots - 1);
    for (int h = 1; h <= helpers; ++h) std::thread([this, h] { Helper(h); }).detach();
    slots_ = 1 + helpers;
  }

  int slots() const { return slots_; }

  void Run(int n, int max_threads, const std::function<void(int, int)>& fn) {
    std::unique_lock<std::mutex> lock(owner_, std::try_to_lock);
    if (!lock.owns_lock()) {  // another plan has the helpers: the other cores are busy
      Inline(n, fn);
      return;
    }
    Job job;
    job.fn = &fn;
    job.n = n;
    job.helpers = std::min(max_threads, slots_) - 1;
    job_.store(&job);
    generation_.fetch_add(1);
    if (sleepers_.load() > 0) generation_.notify_all();
    job.Work(0);
    for (int spins = 0; job.finished.load() < n; ++spins) {
      if (spins < 4096) {
        SINDYRL_PAUSE();
      } else {
        std::this_thread::yield();  // a helper holding an item was descheduled
      }
    }
    job_.store(nullptr);
    while (inside_.load() != 0) SINDYRL_PAUSE();  // no helper still holds &job
    if (job.error) std::rethrow_exception(job.error);
  }

  static void Inline(int n, const std::function<void(int, int)>& fn) {
    for (int i = 0; i < n; ++i) fn(i, 0);
  }

 private:
  void Helper(int slot) {
    uint32_t seen = generation_.load();
    while (true) {
      const auto start = std::chrono::steady_clock::now();
      for (int spins = 0; generation_.load() == seen; ++spins) {
        if ((spins & 255) == 255 && std::chrono::steady_clock::now() - start > kSpin) {
          sleepers_.fetch_add(1);
          generation_.wait(seen);
          sleepers_.fetch_sub(1);
        } else {
          SINDYRL_PAUSE();
        }
      }
      seen = generation_.load();
      // Announce, then look: Run waits for inside_ == 0 after clearing job_, so a job seen
      // here stays alive until this helper leaves it.
      inside_.fetch_add(1);
      Job* job = job_.load();
      if (job != nullptr && slot <= job->helpers) job->Work(slot);
      inside_.fetch_sub(1);
    }
  }

  int slots_ = 1;
  std::mutex owner_;
  std::atomic<Job*> job_{nullptr};
  std::atomic<uint32_t> generation_{0};
  std::atomic<int> inside_{0};
  std::atomic<int> sleepers_{0};
};

Pool& ThePool() {
  static Pool* pool = new Pool;  // never destroyed: detached helpers may outlive main
  return *pool;
}

}  // namespace

int ParallelSlots() { return ThePool().slots(); }

void ParallelFor(int n, int max_threads, const std::function<void(int, int)>& fn) {
  if (n <= 0) return;
  if (max_threads <= 1 || n == 1) {
    Pool::Inline(n, fn);
    return;
  }
  Pool& pool = ThePool();
  if (pool.slots() == 1) {
    Pool::Inline(n, fn);
    return;
  }
  pool.Run(n, max_threads, fn);
}

}  // namespace sindyrl
