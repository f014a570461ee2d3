#include "core/thread_pool.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <sched.h>

#include <algorithm>
#include <thread>

namespace curricullm {

// The cores this process may run on (its affinity mask: taskset, a container's cpuset, or
// mpirun binding each rank to its cores), not all the machine's.
int ThreadPool::hardware_threads() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

ThreadPool::ThreadPool(int threads)
    : threads_(threads > 0 ? threads : hardware_threads()), arena_(threads_) {}

void ThreadPool::parallel_for(int64_t n, int64_t grain,
                              const std::function<void(int64_t, int64_t)>& body) {
  if (n <= 0) return;
  grain = std::max<int64_t>(1, grain);
  int64_t chunks = (n + grain - 1) / grain;
  if (threads_ == 1 || chunks == 1) {
    for (int64_t k = 0; k < chunks; ++k) body(k * grain, std::min(n, (k + 1) * grain));
    return;
  }
  arena_.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<int64_t>(0, chunks, 1),
        [&](const tbb::blocked_range<int64_t>& r) {
          for (int64_t k = r.begin(); k < r.end(); ++k)
            body(k * grain, std::min(n, (k + 1) * grain));
        },
        tbb::simple_partitioner());
  });
}

void ThreadPool::execute(const std::function<void()>& f) {
  arena_.execute(f);
}

}  // namespace curricullm
