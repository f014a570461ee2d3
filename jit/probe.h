// The kernel probe (sandbox layer 6, internal to jit/): runs a freshly linked kernel in a forked
// child on synthetic inputs before anyone uses it.
//
// Inputs, one row per env: all variables 0, all 1, all -1 (each run alone, so a failure can be
// attributed to it), then 77 rows uniform in [-2, 2] from a fixed seed, run as one block (the
// vectorised path and its remainder). Rejected, with a sentence for the LLM: a NaN or infinite
// reward, a signal (SIGFPE from an integer division by zero, SIGSEGV, ...), a write outside
// reward[begin, end), no answer within the time limit, or more than 50 us of CPU per env (the
// best of three timings, thread CPU time, so a loaded machine does not cause rejections).
#pragma once

#include <string>

#include "core/batch_env.h"
#include "core/schema.h"

namespace curricullm::jit {

inline constexpr double kProbeMaxMicrosecondsPerEnv = 50.0;

struct ProbeResult {
  std::string diagnostics;    // "" when the kernel passed, else one "reward.cpp: error: ..." line
  bool deterministic = true;  // false for a wall-clock time-out (machine load may cause it)
};

ProbeResult probe_kernel(RewardKernelFn kernel, const Schema& schema, int timeout_ms);

}  // namespace curricullm::jit
