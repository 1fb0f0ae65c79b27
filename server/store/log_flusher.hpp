#pragma once
// --fsync batch: syncs the logs written since its last pass, every period_ms. A sync that fails
// leaves its log broken() (record_log.hpp): its journal rewrites the session's files from
// memory before it takes another change.

#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "store/record_log.hpp"

namespace sindyrl::store {

class LogFlusher {
 public:
  explicit LogFlusher(int period_ms);
  ~LogFlusher();  // a last pass, then the thread stops
  void MarkDirty(const std::shared_ptr<RecordLog>& log);
  void FlushNow();

 private:
  void Run();
  int period_ms_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::map<const RecordLog*, std::shared_ptr<RecordLog>> dirty_;
  std::thread thread_;
};

}  // namespace sindyrl::store
