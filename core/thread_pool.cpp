#include "core/thread_pool.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <thread>

namespace curricullm {

int ThreadPool::hardware_threads() {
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
