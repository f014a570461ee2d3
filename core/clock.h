// Wall-clock helpers for the time splits every layer reports (physics, reward, update, loop
// stages). Steady clock for durations, the system clock only for timestamps written to files.
#pragma once

#include <chrono>

namespace curricullm {

using SteadyClock = std::chrono::steady_clock;

// Seconds elapsed on the steady clock since `start`.
inline double seconds_since(SteadyClock::time_point start) {
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

// Seconds since the Unix epoch (for timestamps in run files and logs).
inline double unix_time_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace curricullm
