#pragma once
// The daemon's sessions by id. Lookups take a shared lock only long enough to copy a
// shared_ptr; a request keeps its session alive, so a DELETE during a request is safe and
// sessions never wait for each other.

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <shared_mutex>
#include <string>
#include <vector>

#include "session/session.hpp"

namespace sindyrl {

class SessionRegistry {
 public:
  // Builds the session (which may throw Error(kInvalidArgument) for a bad library) under a
  // fresh random id and stores it.
  std::shared_ptr<Session> Create(SessionConfig config);
  // Null when there is no such session.
  std::shared_ptr<Session> Find(const std::string& id) const;
  // False when there was no such session.
  bool Remove(const std::string& id);
  // In creation order.
  std::vector<std::shared_ptr<Session>> List() const;
  size_t size() const;

 private:
  struct Entry {
    uint64_t sequence = 0;
    std::shared_ptr<Session> session;
  };
  std::string NewId();  // 16 lowercase hex digits from std::random_device

  mutable std::shared_mutex mu_;
  std::map<std::string, Entry> sessions_;
  uint64_t next_sequence_ = 0;

  std::mutex random_mu_;
  std::random_device random_;
};

}  // namespace sindyrl
