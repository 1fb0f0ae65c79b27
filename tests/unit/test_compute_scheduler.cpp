// ComputeScheduler: the per-tenant cap, and freed slots going to the tenants in turn. Ordered by
// counts (waiting()), never by sleeps.

#include <atomic>
#include <catch2/catch.hpp>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "session/compute_scheduler.hpp"

using sindyrl::ComputeScheduler;

namespace {

void UntilWaiting(const ComputeScheduler& s, int n) {
  while (s.waiting() != n) std::this_thread::yield();
}

}  // namespace

TEST_CASE("a tenant at its cap waits; another tenant is served at once", "[scheduler]") {
  ComputeScheduler s(2, 1);
  std::optional<ComputeScheduler::Turn> first(s.Enter("a"));
  std::atomic<bool> second_in{false};
  std::thread second([&] {
    const ComputeScheduler::Turn turn = s.Enter("a");
    second_in = true;
  });
  UntilWaiting(s, 1);
  {
    const ComputeScheduler::Turn other = s.Enter("b");  // a free slot, and b holds none
    CHECK(s.running() == 2);
    CHECK(!second_in);
  }
  CHECK(!second_in);  // the free slot is b's to give back, not a's to take past its cap
  first.reset();
  second.join();
  CHECK(second_in);
  CHECK(s.running() == 0);
  CHECK(s.waiting() == 0);
}

TEST_CASE("freed slots go to the tenants in turn, each tenant's waiters in order", "[scheduler]") {
  ComputeScheduler s(1, 1);
  std::optional<ComputeScheduler::Turn> held(s.Enter("x"));
  std::mutex mu;
  std::vector<std::string> order;
  std::vector<std::thread> waiters;
  int queued = 0;
  for (const char* name : {"a1", "a2", "a3", "b1", "c1", "b2"}) {
    const std::string tenant(1, name[0]);
    waiters.emplace_back([&, tenant, name] {
      const ComputeScheduler::Turn turn = s.Enter(tenant);
      std::lock_guard lock(mu);
      order.emplace_back(name);
    });
    UntilWaiting(s, ++queued);
  }
  held.reset();
  for (auto& t : waiters) t.join();
  CHECK(order == std::vector<std::string>{"a1", "b1", "c1", "a2", "b2", "a3"});
}

TEST_CASE("the cap is clamped to the slots, and a default turn holds nothing", "[scheduler]") {
  ComputeScheduler s(2, 5);
  CHECK(s.per_tenant() == 2);
  const ComputeScheduler::Turn a = s.Enter("a");
  const ComputeScheduler::Turn b = s.Enter("a");
  CHECK(s.running() == 2);
  const ComputeScheduler::Turn none;
  CHECK(s.running() == 2);
}
