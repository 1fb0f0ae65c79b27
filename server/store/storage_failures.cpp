#include "store/storage_failures.hpp"

#include <atomic>

namespace sindyrl::store {
namespace {

std::array<std::atomic<uint64_t>, kStorageOperations> failures{};

}  // namespace

const char* StorageOperationName(StorageOperation op) {
  switch (op) {
    case StorageOperation::kAppend:
      return "append";
    case StorageOperation::kFlush:
      return "flush";
    case StorageOperation::kSnapshot:
      return "snapshot";
    case StorageOperation::kCreate:
      return "create";
    case StorageOperation::kDelete:
      return "delete";
  }
  return "?";
}

void CountStorageFailure(StorageOperation op) {
  failures[static_cast<size_t>(op)].fetch_add(1, std::memory_order_relaxed);
}

std::array<uint64_t, kStorageOperations> StorageFailureCounts() {
  std::array<uint64_t, kStorageOperations> out{};
  for (size_t i = 0; i < out.size(); ++i) out[i] = failures[i].load(std::memory_order_relaxed);
  return out;
}

}  // namespace sindyrl::store
