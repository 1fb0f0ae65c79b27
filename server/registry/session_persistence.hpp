#pragma once
// What the registry needs of durable storage (server/store/ implements it for --data-dir):
// a new session's files are written before the session becomes visible, and a deleted one's
// are removed before it disappears, so a restart never resurrects or loses one.

#include <string>

#include "session/session.hpp"

namespace sindyrl {

class SessionPersistence {
 public:
  virtual ~SessionPersistence() = default;
  // Writes the session's files and attaches its journal. Throws (nothing is left behind).
  virtual void Create(Session* session, const std::string& tenant) = 0;
  // Deletes the session's files for good. Throws when they cannot be removed.
  virtual void Remove(const std::string& id) = 0;
};

}  // namespace sindyrl
