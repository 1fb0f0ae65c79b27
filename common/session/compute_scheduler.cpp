#include "session/compute_scheduler.hpp"

#include <algorithm>

namespace sindyrl {

ComputeScheduler::ComputeScheduler(int slots, int per_tenant)
    : slots_(std::max(1, slots)),
      per_tenant_(std::clamp(per_tenant, 1, std::max(1, slots))),
      free_(slots_) {}

ComputeScheduler::Turn::Turn(Turn&& other) noexcept
    : owner_(other.owner_), tenant_(std::move(other.tenant_)) {
  other.owner_ = nullptr;
}

ComputeScheduler::Turn::~Turn() {
  if (owner_) owner_->Leave(tenant_);
}

ComputeScheduler::Turn ComputeScheduler::Enter(const std::string& tenant) {
  std::unique_lock lock(mu_);
  Tenant& t = tenants_[tenant];
  Waiter w;
  if (t.waiters.empty()) turns_.push_back(tenant);
  t.waiters.push_back(&w);
  DispatchLocked();
  granted_.wait(lock, [&w] { return w.granted; });
  return Turn(this, tenant);
}

void ComputeScheduler::Leave(const std::string& tenant) {
  std::lock_guard lock(mu_);
  ++free_;
  const auto it = tenants_.find(tenant);
  if (it != tenants_.end()) {
    --it->second.running;
    if (it->second.running == 0 && it->second.waiters.empty()) tenants_.erase(it);
  }
  DispatchLocked();
}

void ComputeScheduler::DispatchLocked() {
  bool any = false;
  // One pass over the tenants in turn per free slot; a tenant at its cap keeps its place.
  while (free_ > 0) {
    auto next = std::find_if(turns_.begin(), turns_.end(), [this](const std::string& name) {
      return tenants_.at(name).running < per_tenant_;
    });
    if (next == turns_.end()) break;
    const std::string name = *next;
    turns_.erase(next);
    Tenant& t = tenants_.at(name);
    t.waiters.front()->granted = true;
    t.waiters.pop_front();
    ++t.running;
    --free_;
    any = true;
    if (!t.waiters.empty()) turns_.push_back(name);  // to the back: the others go first
  }
  if (any) granted_.notify_all();
}

int ComputeScheduler::running() const {
  std::lock_guard lock(mu_);
  return slots_ - free_;
}

int ComputeScheduler::waiting() const {
  std::lock_guard lock(mu_);
  int n = 0;
  for (const auto& [name, t] : tenants_) n += static_cast<int>(t.waiters.size());
  return n;
}

}  // namespace sindyrl
