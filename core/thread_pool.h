// ThreadPool: the one TBB arena everything runs in (env blocks, learner tasks).
//
// parallel_for splits [0, n) into fixed chunks of `grain` items and runs each chunk as one task,
// so which items share a task never depends on the thread count. Callers keep results
// deterministic by writing only per-item (or per-chunk) outputs and reducing in index order.
#pragma once

#include <tbb/task_arena.h>

#include <cstdint>
#include <functional>

namespace curricullm {

class ThreadPool {
 public:
  // threads <= 0: all hardware threads.
  explicit ThreadPool(int threads = 0);
  int threads() const { return threads_; }
  // Runs body(begin, end) over fixed chunks [k*grain, min(n, (k+1)*grain)).
  void parallel_for(int64_t n, int64_t grain,
                    const std::function<void(int64_t begin, int64_t end)>& body);
  // Runs `f` inside the arena (so nested TBB calls use this pool's threads).
  void execute(const std::function<void()>& f);

  static int hardware_threads();

 private:
  int threads_;
  tbb::task_arena arena_;
};

}  // namespace curricullm
