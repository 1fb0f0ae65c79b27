#include "store/log_flusher.hpp"

#include <chrono>

#include "spdlog/spdlog.h"
#include "store/storage_failures.hpp"

namespace sindyrl::store {

LogFlusher::LogFlusher(int period_ms) : period_ms_(period_ms), thread_([this] { Run(); }) {}

LogFlusher::~LogFlusher() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void LogFlusher::MarkDirty(const std::shared_ptr<RecordLog>& log) {
  std::lock_guard lock(mu_);
  dirty_.emplace(log.get(), log);
}

void LogFlusher::FlushNow() {
  std::map<const RecordLog*, std::shared_ptr<RecordLog>> batch;
  {
    std::lock_guard lock(mu_);
    batch.swap(dirty_);
  }
  for (auto& [p, log] : batch) {
    try {
      log->Sync();
    } catch (const std::exception& e) {
      // The log is broken now: its session rewrites its files before its next change.
      CountStorageFailure(StorageOperation::kFlush);
      spdlog::error(
          "{}; the changes acknowledged since the last sync are durable once the "
          "session's files are rewritten, before its next change",
          e.what());
    }
  }
}

void LogFlusher::Run() {
  std::unique_lock lock(mu_);
  while (!stop_) {
    cv_.wait_for(lock, std::chrono::milliseconds(period_ms_));
    lock.unlock();
    FlushNow();
    lock.lock();
  }
  lock.unlock();
  FlushNow();
}

}  // namespace sindyrl::store
