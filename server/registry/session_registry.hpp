#pragma once
// The daemon's sessions by id, each owned by one tenant. Lookups take a shared lock only long
// enough to copy a shared_ptr; a request keeps its session alive, so a DELETE during a request
// is safe and sessions never wait for each other. A session of another tenant is, to every
// method here, a session that does not exist.

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <shared_mutex>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "registry/session_persistence.hpp"
#include "session/session.hpp"

namespace sindyrl {

// The tenant of a daemon started without --tokens.
inline constexpr const char* kAnonymousTenant = "anonymous";

struct RegistryOptions {
  // Non-empty: every id this daemon creates is "NODE-" + 16 hex digits, so a proxy can route
  // by the prefix. Letters, digits, at most kMaxNodeIdLength (see ValidNodeId).
  std::string node_id;
  size_t max_sessions = 10000;            // in all; creation beyond: 429 resource_exhausted
  size_t max_sessions_per_tenant = 1000;  // per tenant; likewise
  // --data-dir: sessions are written there before they are visible and their files deleted
  // with them. Null: in memory only.
  std::shared_ptr<SessionPersistence> store;
  // Where every session's plans and fits take turns (--threads, --max-threads-per-tenant);
  // null: they run at once.
  std::shared_ptr<ComputeScheduler> scheduler;
};

inline constexpr size_t kMaxNodeIdLength = 32;
// Nothing when `name` is a valid node id, else what is wrong (field "": the issue is the id's as
// a whole, and its Sentence() quotes the id).
Issue ValidateNodeId(const std::string& name);

class SessionRegistry {
 public:
  explicit SessionRegistry(RegistryOptions options = {});

  // Builds the session (which may throw Error(kInvalidArgument) for a bad library) under a
  // fresh random id, owned by `tenant`, and stores it (with a store: its files are written
  // first, and Error(kInternal) when they cannot be). Error(kResourceExhausted) when a
  // session limit would be passed.
  std::shared_ptr<Session> Create(SessionConfig config, const std::string& tenant);
  // Stores a session built elsewhere (e.g. restored from disk) under its own id. False when
  // the id is taken. Does not apply the session limits: what was stored is served.
  bool Insert(std::shared_ptr<Session> session, const std::string& tenant);
  // Null when there is no such session or it belongs to another tenant.
  std::shared_ptr<Session> Find(const std::string& id, const std::string& tenant) const;
  // False when there was no such session (or it belongs to another tenant). With a store,
  // the files are deleted first (Error(kInternal) when they cannot be: the session stays).
  bool Remove(const std::string& id, const std::string& tenant);
  // The tenant's sessions in creation order.
  std::vector<std::shared_ptr<Session>> List(const std::string& tenant) const;
  // Every session of every tenant, in creation order, with its tenant (for metrics, storage).
  std::vector<std::pair<std::string, std::shared_ptr<Session>>> ListAll() const;
  size_t size() const;
  size_t size(const std::string& tenant) const;
  const RegistryOptions& options() const { return options_; }

 private:
  struct Entry {
    uint64_t sequence = 0;
    std::string tenant;
    std::shared_ptr<Session> session;
  };
  std::string NewId();  // [node_id "-"] + 16 lowercase hex digits from std::random_device
  std::vector<Entry> SortedEntries(const std::string* tenant) const;

  RegistryOptions options_;
  mutable std::shared_mutex mu_;
  std::map<std::string, Entry> sessions_;
  std::map<std::string, size_t> per_tenant_;
  uint64_t next_sequence_ = 0;
  // Creations in progress (ids reserved, counted against the limits) while their files are
  // written outside the lock.
  std::set<std::string> pending_;
  std::map<std::string, size_t> pending_per_tenant_;

  std::mutex random_mu_;
  std::random_device random_;
};

}  // namespace sindyrl
