#pragma once
// One persistent helper thread per extra core (one on a 2-core machine), shared by every planner
// in the process: ParallelFor(n, fn) runs fn(i, slot) for i in [0, n) on the calling thread and
// on the helpers that are free, items claimed one at a time from a shared counter. Which thread
// runs which item is not fixed, so callers make each item's result independent of it (each item
// writes its own outputs; slot only picks per-thread scratch). If another ParallelFor holds the
// helpers (another session planning at the same time), the caller runs every item itself: the
// other core is busy anyway. Helpers spin briefly after a job, then sleep on a futex, so
// back-to-back evaluations (CEM's iterations, consecutive plans) do not pay a wake-up.

#include <functional>

namespace sindyrl {

// Slots a ParallelFor may use: 1 (the caller) + helpers. At most kMaxParallelSlots.
constexpr int kMaxParallelSlots = 8;
int ParallelSlots();

// max_threads ≤ 1 (or n ≤ 1): every item on the caller, in order. Exceptions thrown by fn reach
// the caller (the first one; the remaining items are skipped) after every started item ended.
void ParallelFor(int n, int max_threads, const std::function<void(int item, int slot)>& fn);

}  // namespace sindyrl
