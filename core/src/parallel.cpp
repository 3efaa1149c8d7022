#include "vobj/core/parallel.h"

#include <omp.h>

#include <atomic>
#include <cstdlib>

namespace vobj {
namespace {
std::atomic<int> overrideThreads{0};

int fromEnvironment() {
  for (const char* name : {"VOBJ_THREADS", "OMP_NUM_THREADS"}) {
    if (const char* v = std::getenv(name)) {
      const int n = std::atoi(v);
      if (n > 0) return n;
    }
  }
  return omp_get_num_procs();
}
}  // namespace

int defaultThreadCount() {
  const int o = overrideThreads.load();
  if (o > 0) return o;
  static const int env = fromEnvironment();
  return env;
}

void setDefaultThreadCount(int threads) { overrideThreads.store(threads > 0 ? threads : 0); }

}  // namespace vobj
