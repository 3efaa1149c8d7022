#pragma once
// The one tasking layer of VObjects: parallelFor over OpenMP. Work items must be independent;
// results must not depend on which thread ran an item (rendering invariant 5: determinism).
#include <cstdint>
#include <exception>
#include <atomic>
#include <mutex>

namespace vobj {

// Threads used when a call passes threads <= 0: VOBJ_THREADS, else OMP_NUM_THREADS, else all cores.
int defaultThreadCount();
void setDefaultThreadCount(int threads);  // <= 0 restores the environment default

// Calls fn(i) for every i in [begin, end), dynamically scheduled in chunks of `grain`.
// The first exception thrown by any fn is rethrown on the calling thread after all work stops.
template <class Fn>
void parallelFor(std::int64_t begin, std::int64_t end, Fn&& fn, int threads = 0, std::int64_t grain = 1) {
  if (end <= begin) return;
  const int t = threads > 0 ? threads : defaultThreadCount();
  std::exception_ptr error;
  std::mutex errorMutex;
  std::atomic<bool> failed{false};
  if (grain < 1) grain = 1;
#pragma omp parallel for schedule(dynamic, grain) num_threads(t)
  for (std::int64_t i = begin; i < end; ++i) {
    if (failed.load(std::memory_order_relaxed)) continue;
    try {
      fn(i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(errorMutex);
      if (!error) error = std::current_exception();
      failed.store(true);
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace vobj
