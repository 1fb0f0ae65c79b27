#pragma once
// The daemon's computations (plans, fits, a learner's training on a push) take turns here:
// `slots` run at once, at most `per_tenant` of one tenant, and a freed slot goes to the tenants
// with waiters in turn (round robin), each tenant's own waiters first come, first served. A
// session takes its turn after its own lock, so a request that waits for its session holds no
// slot, and one tenant's queue cannot starve another's.

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <utility>

namespace sindyrl {

class ComputeScheduler {
 public:
  // Both at least 1 (per_tenant is clamped to slots).
  ComputeScheduler(int slots, int per_tenant);
  ComputeScheduler(const ComputeScheduler&) = delete;
  ComputeScheduler& operator=(const ComputeScheduler&) = delete;

  // A slot held until destruction.
  class Turn {
   public:
    Turn() = default;
    Turn(Turn&& other) noexcept;
    Turn& operator=(Turn&&) = delete;
    ~Turn();

   private:
    friend class ComputeScheduler;
    Turn(ComputeScheduler* owner, std::string tenant) : owner_(owner), tenant_(std::move(tenant)) {}
    ComputeScheduler* owner_ = nullptr;
    std::string tenant_;
  };
  // Waits for a slot of `tenant`'s.
  Turn Enter(const std::string& tenant);

  int slots() const { return slots_; }
  int per_tenant() const { return per_tenant_; }
  // Computations running and waiting now (metrics, tests).
  int running() const;
  int waiting() const;

 private:
  struct Waiter {
    bool granted = false;
  };
  struct Tenant {
    int running = 0;
    std::deque<Waiter*> waiters;
  };
  void Leave(const std::string& tenant);
  void DispatchLocked();  // grants free slots to waiters, tenants in turn

  const int slots_;
  const int per_tenant_;
  mutable std::mutex mu_;
  std::condition_variable granted_;
  int free_;
  std::map<std::string, Tenant> tenants_;  // those running or waiting
  std::deque<std::string> turns_;          // tenants with waiters, next to be served first
};

}  // namespace sindyrl
