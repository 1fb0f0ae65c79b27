#include "session_registry.hpp"

#include <algorithm>
#include <chrono>

namespace sindyrl {

std::string SessionRegistry::NewId() {
  uint64_t bits = 0;
  {
    std::lock_guard lock(random_mu_);
    bits = (static_cast<uint64_t>(random_()) << 32) ^ static_cast<uint64_t>(random_());
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id(16, '0');
  for (int i = 15; i >= 0; --i, bits >>= 4) id[static_cast<size_t>(i)] = kHex[bits & 0xf];
  return id;
}

std::shared_ptr<Session> SessionRegistry::Create(SessionConfig config) {
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  // Building a session takes microseconds (a library and a planner), so it happens under the
  // lock: the id stays unused until it is stored.
  std::unique_lock lock(mu_);
  std::string id = NewId();
  while (sessions_.count(id)) id = NewId();
  auto session = std::make_shared<Session>(id, std::move(config), now);
  sessions_[id] = Entry{next_sequence_++, session};
  return session;
}

std::shared_ptr<Session> SessionRegistry::Find(const std::string& id) const {
  std::shared_lock lock(mu_);
  const auto it = sessions_.find(id);
  return it == sessions_.end() ? nullptr : it->second.session;
}

bool SessionRegistry::Remove(const std::string& id) {
  std::shared_ptr<Session> removed;  // destroyed after the lock is released
  std::unique_lock lock(mu_);
  const auto it = sessions_.find(id);
  if (it == sessions_.end()) return false;
  removed = std::move(it->second.session);
  sessions_.erase(it);
  return true;
}

std::vector<std::shared_ptr<Session>> SessionRegistry::List() const {
  std::vector<Entry> entries;
  {
    std::shared_lock lock(mu_);
    entries.reserve(sessions_.size());
    for (const auto& [id, entry] : sessions_) entries.push_back(entry);
  }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.sequence < b.sequence; });
  std::vector<std::shared_ptr<Session>> out;
  out.reserve(entries.size());
  for (auto& e : entries) out.push_back(std::move(e.session));
  return out;
}

size_t SessionRegistry::size() const {
  std::shared_lock lock(mu_);
  return sessions_.size();
}

}  // namespace sindyrl
