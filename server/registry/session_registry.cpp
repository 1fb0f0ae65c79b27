#include "registry/session_registry.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>

#include "core/error.hpp"

namespace sindyrl {

Issue ValidateNodeId(const std::string& name) {
  const auto issue = [](std::string sentence) {
    return FieldIssue{"", std::move(sentence), false};
  };
  if (name.empty()) return issue("the node id is empty");
  if (name.size() > kMaxNodeIdLength) {
    return issue("the node id '" + name.substr(0, kMaxNodeIdLength) + "...' is longer than " +
                 std::to_string(kMaxNodeIdLength) + " characters");
  }
  for (const char c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c))) {
      return issue("the node id '" + name + "' may hold only letters and digits");
    }
  }
  return std::nullopt;
}

SessionRegistry::SessionRegistry(RegistryOptions options) : options_(std::move(options)) {
  if (!options_.node_id.empty()) {
    if (const Issue issue = ValidateNodeId(options_.node_id)) ThrowInvalid(issue->Sentence());
  }
}

std::string SessionRegistry::NewId() {
  uint64_t bits = 0;
  {
    std::lock_guard lock(random_mu_);
    bits = (static_cast<uint64_t>(random_()) << 32) ^ static_cast<uint64_t>(random_());
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id(16, '0');
  for (int i = 15; i >= 0; --i, bits >>= 4) id[static_cast<size_t>(i)] = kHex[bits & 0xf];
  return options_.node_id.empty() ? id : options_.node_id + "-" + id;
}

std::shared_ptr<Session> SessionRegistry::Create(SessionConfig config, const std::string& tenant) {
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  // The id and the place under the limits are reserved under the lock; the session is built
  // (microseconds) and its files written (fsyncs: milliseconds) outside it, so lookups never
  // wait for a disk.
  std::string id;
  {
    std::unique_lock lock(mu_);
    const size_t held = sessions_.size() + pending_.size();
    if (held >= options_.max_sessions) {
      throw Error(ErrorCode::kResourceExhausted,
                  "this daemon holds " + std::to_string(held) +
                      " sessions, its limit (--max-sessions); delete one first");
    }
    const auto owned = per_tenant_.find(tenant);
    const auto pending = pending_per_tenant_.find(tenant);
    const size_t mine = (owned == per_tenant_.end() ? 0 : owned->second) +
                        (pending == pending_per_tenant_.end() ? 0 : pending->second);
    if (mine >= options_.max_sessions_per_tenant) {
      throw Error(ErrorCode::kResourceExhausted,
                  "this tenant holds " + std::to_string(mine) +
                      " sessions, its limit (--max-sessions-per-tenant); delete one first");
    }
    id = NewId();
    while (sessions_.count(id) || pending_.count(id)) id = NewId();
    pending_.insert(id);
    ++pending_per_tenant_[tenant];
  }
  const auto release = [&] {
    pending_.erase(id);
    if (--pending_per_tenant_[tenant] == 0) pending_per_tenant_.erase(tenant);
  };
  std::shared_ptr<Session> session;
  try {
    session = std::make_shared<Session>(id, std::move(config), now);
    session->set_scheduler(options_.scheduler, tenant);
    if (options_.store) options_.store->Create(session.get(), tenant);
  } catch (...) {
    std::unique_lock lock(mu_);
    release();
    throw;
  }
  std::unique_lock lock(mu_);
  release();
  sessions_[id] = Entry{next_sequence_++, tenant, session};
  ++per_tenant_[tenant];
  return session;
}

bool SessionRegistry::Insert(std::shared_ptr<Session> session, const std::string& tenant) {
  std::unique_lock lock(mu_);
  const std::string id = session->id();
  if (sessions_.count(id)) return false;
  session->set_scheduler(options_.scheduler, tenant);
  sessions_[id] = Entry{next_sequence_++, tenant, std::move(session)};
  ++per_tenant_[tenant];
  return true;
}

std::shared_ptr<Session> SessionRegistry::Find(const std::string& id,
                                               const std::string& tenant) const {
  std::shared_lock lock(mu_);
  const auto it = sessions_.find(id);
  if (it == sessions_.end() || it->second.tenant != tenant) return nullptr;
  return it->second.session;
}

bool SessionRegistry::Remove(const std::string& id, const std::string& tenant) {
  std::shared_ptr<Session> removed;  // destroyed after the lock is released
  if (options_.store) {
    {
      std::shared_lock lock(mu_);
      const auto it = sessions_.find(id);
      if (it == sessions_.end() || it->second.tenant != tenant) return false;
      removed = it->second.session;
    }
    // Files first, outside the lock (a rename and a directory sync): a session whose files
    // cannot be deleted stays, rather than coming back at the next start.
    options_.store->Remove(id);
  }
  std::unique_lock lock(mu_);
  const auto it = sessions_.find(id);
  if (it == sessions_.end() || it->second.tenant != tenant) return false;
  if (removed && it->second.session != removed) return false;  // a racing DELETE won
  removed = std::move(it->second.session);
  if (--per_tenant_[tenant] == 0) per_tenant_.erase(tenant);
  sessions_.erase(it);
  removed->activity().Close();  // its event streams end
  return true;
}

std::vector<SessionRegistry::Entry> SessionRegistry::SortedEntries(
    const std::string* tenant) const {
  std::vector<Entry> entries;
  {
    std::shared_lock lock(mu_);
    entries.reserve(sessions_.size());
    for (const auto& [id, entry] : sessions_) {
      if (!tenant || entry.tenant == *tenant) entries.push_back(entry);
    }
  }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.sequence < b.sequence; });
  return entries;
}

std::vector<std::shared_ptr<Session>> SessionRegistry::List(const std::string& tenant) const {
  std::vector<std::shared_ptr<Session>> out;
  for (auto& e : SortedEntries(&tenant)) out.push_back(std::move(e.session));
  return out;
}

std::vector<std::pair<std::string, std::shared_ptr<Session>>> SessionRegistry::ListAll() const {
  std::vector<std::pair<std::string, std::shared_ptr<Session>>> out;
  for (auto& e : SortedEntries(nullptr)) out.emplace_back(e.tenant, std::move(e.session));
  return out;
}

size_t SessionRegistry::size() const {
  std::shared_lock lock(mu_);
  return sessions_.size();
}

size_t SessionRegistry::size(const std::string& tenant) const {
  std::shared_lock lock(mu_);
  const auto it = per_tenant_.find(tenant);
  return it == per_tenant_.end() ? 0 : it->second;
}

}  // namespace sindyrl
