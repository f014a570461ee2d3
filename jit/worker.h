// The compile worker (internal to jit/): runs compile_translation_unit in a forked child so a
// compiler crash or hang becomes a diagnostic (sandbox layer 5).
#pragma once

#include "jit/compiler.h"

namespace curricullm::jit {

struct WorkerHooks {            // test hooks: make the worker fail the way a broken compiler would
  bool simulate_crash = false;  // SIGSEGV inside the worker
  bool simulate_hang = false;   // the worker never answers
};

struct WorkerResult {
  CompilerOutput output;
  bool deterministic = true;  // false for crashes and time-outs (never cached)
};

WorkerResult run_compile_worker(const CompileRequest& request, int timeout_ms,
                                const WorkerHooks& hooks = {});

}  // namespace curricullm::jit
