// Wall-clock helpers for the time splits every layer reports (physics, reward, update, loop
// stages). Steady clock for durations, the system clock only for timestamps written to files.
#pragma once

#include <chrono>
#include <cstdio>
#include <ctime>
#include <string>

namespace curricullm {

using SteadyClock = std::chrono::steady_clock;

// Seconds elapsed on the steady clock since `start`.
inline double seconds_since(SteadyClock::time_point start) {
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

// CPU seconds of this process (all threads), for CPU-time ratios beside wall time.
inline double process_cpu_seconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

// Seconds since the Unix epoch (for timestamps in run files and logs).
inline double unix_time_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// "1h05m" or "3m07s" for progress lines and estimates; "?" for a negative or absurd value.
inline std::string duration_text(double seconds) {
  if (!(seconds >= 0) || seconds > 1e8) return "?";
  long total = static_cast<long>(seconds + 0.5);
  char buf[32];
  if (total >= 3600)
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", total / 3600, total / 60 % 60);
  else
    std::snprintf(buf, sizeof buf, "%ldm%02lds", total / 60, total % 60);
  return buf;
}

}  // namespace curricullm
