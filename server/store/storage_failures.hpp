#pragma once
// sindyrld_storage_failures_total: how often a write to the data directory failed, by what the
// store was doing. Process-wide (a daemon has one store); GET /metrics reads it.

#include <array>
#include <cstdint>

namespace sindyrl::store {

enum class StorageOperation {
  kAppend,    // a request's record (transitions, model) could not be written or synced
  kFlush,     // --fsync batch: the background sync of a log failed
  kSnapshot,  // a compaction or a rewrite after an earlier failure
  kCreate,    // a new session's files
  kDelete,    // a deleted session's files
};
inline constexpr int kStorageOperations = 5;

const char* StorageOperationName(StorageOperation op);  // "append", "flush", ...
void CountStorageFailure(StorageOperation op);
// Indexed by StorageOperation.
std::array<uint64_t, kStorageOperations> StorageFailureCounts();

}  // namespace sindyrl::store
