// A guard around calls into generated code (JIT reward kernels): a synchronous fault inside the
// call (SIGFPE, SIGSEGV, SIGBUS, SIGILL) returns to the caller as a signal number instead of
// killing the process, so that a kernel that faults at run time fails its candidate, not the run.
//
// The sandbox (jit/sandbox_ast.cpp) already refuses every construct known to trap (integer
// division by a non-constant, out-of-range shifts, float-to-int conversions, pointers, recursion,
// unbounded loops); this is the second line, for whatever a compiler bug or a future rule change
// lets through. The kernel must be plain code: it may hold no lock and own no resource, because a
// fault abandons it mid-call (JIT kernels only read columns and write rewards).
//
// Handlers are installed once per process, with SA_NODEFER so that no signal stays blocked after
// the jump back. A fault outside a guarded call (any other code of the process) goes to the
// handler that was installed before, or to the default action, exactly as without the guard.
// Any number of threads may be inside guarded calls at once; each has its own jump target.
#pragma once

#include <cstdint>
#include <string>

namespace curricullm {

using GuardedKernelFn = void (*)(const float* const* columns, int64_t begin, int64_t end,
                                 float* reward);

// 0 when `fn(columns, begin, end, reward)` returned normally, else the signal that stopped it.
int call_guarded(GuardedKernelFn fn, const float* const* columns, int64_t begin, int64_t end,
                 float* reward);

// "SIGFPE (arithmetic fault, e.g. integer division by zero)", "SIGSEGV (invalid memory access)",
// ... or "signal N".
std::string describe_fault_signal(int signal);
// "SIGSEGV", "SIGFPE", "SIGXCPU", ... or "signal N" (also for the JIT's forked workers).
std::string signal_name(int signal);

}  // namespace curricullm
