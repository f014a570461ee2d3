// BusyClock: the wall time during which at least one of possibly concurrent activities (the
// K candidates' LLM calls or compiles) was in flight, i.e. the union of their intervals; the
// loop's LLM and compile time shares (timing.json) are read from two of them.
#pragma once

#include <mutex>

#include "core/clock.h"

namespace curricullm {

class BusyClock {
 public:
  void begin() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (active_++ == 0) start_ = SteadyClock::now();
  }
  void end() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (--active_ == 0) seconds_ += seconds_since(start_);
  }
  double seconds() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return seconds_ + (active_ > 0 ? seconds_since(start_) : 0.0);
  }

 private:
  mutable std::mutex mutex_;
  int active_ = 0;
  SteadyClock::time_point start_;
  double seconds_ = 0;
};

struct BusyScope {
  explicit BusyScope(BusyClock& clock) : clock(clock) { clock.begin(); }
  ~BusyScope() { clock.end(); }
  BusyClock& clock;
};

}  // namespace curricullm
