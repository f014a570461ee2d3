// The reward JIT: LLM-written reward snippets -> checked, optimised, vectorised machine code.
//
// compile_reward(schema, source) wraps the snippet (which defines
// `float reward_curriculum(const State& s)`) in the generated State struct and SoA loop of
// kernels/codegen.h -- the very texts the ahead-of-time built-ins are compiled from -- and
// compiles it with Clang/LLVM 16 for the host CPU (target cpu x86-64 plus the host's features,
// -O3 with loop and SLP vectorisation, 512-bit vectors where the host has AVX-512,
// -fveclib=libmvec, -ffp-contract=off, no fast-math: the AOT twin's floating-point rules).
// The object is linked in-process with ORC LLJIT; the returned RewardKernel keeps it alive.
//
// Sandbox, every layer enforced (and tested) on its own:
//   1. in-memory file system: the only file is the reward API header; no host file or system
//      header can be included;
//   2. preprocessor and AST checks on the snippet (asm, goto, while/do, loops other than
//      `for (int i = <lit>; i < <lit <= 64>; ++i)`, pointers, address-of, references other than
//      `const State&`, recursion, mutable globals and statics, new/delete, throw/try, calls to
//      anything outside the API header or the snippet, code-placing attributes, non-allow-listed
//      `__builtin_*`, variadic functions, macros, pragmas, array indices that may leave the
//      array, VLAs, templates, lambdas, user-defined types);
//   3. a scan of the optimised IR: external symbols must be on the allow-list (the math
//      functions and their libmvec variants), no inline asm, no mutable or external globals, no
//      static constructors, aliases or sections;
//   4. ORC resolves only allow-listed symbols;
//   5. the compiler runs in a forked worker process with a wall-clock limit (and CPU and memory
//      rlimits): its crash or hang is reported as a diagnostic, never taken down the caller;
//   6. each new kernel is probed in a forked child on synthetic inputs (all 0, all 1, all -1,
//      random in [-2, 2]): NaN/Inf rewards, SIGFPE, crashes and over-long runs are rejected.
// Choices beyond the reward API contract (DESIGN.md): immutable file-scope constants (`constexpr
// float w = 0.2f;`) are allowed because they hold no state; `i++` is accepted like `++i`.
//
// Diagnostics are clang-style lines `reward.cpp:LINE:COL: error: ...` whose positions point into
// the user's snippet (not the generated wrapper), short enough to send back to the LLM.
//
// Cache: results are keyed by (source, schema, compiler flags, LLVM version, host features,
// sandbox version, probe on/off) and kept in memory and on disk ($CURRICULLM_CACHE, default
// ~/.cache/curricullm, folder jit/): a re-run of a run links cached objects instead of
// compiling. Only deterministic outcomes are cached (not compiler crashes or time-outs).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/schema.h"
#include "kernels/reward_kernel.h"

namespace curricullm {

// The longest reward snippet the sandbox takes (a reward function is far shorter).
inline constexpr size_t kMaxRewardSourceBytes = 256 * 1024;

// The compile worker's default wall-clock limit: $CURRICULLM_COMPILE_TIMEOUT_MS when set (a
// whole number of milliseconds in [1000, 3600000]; std::invalid_argument naming it otherwise),
// else 20000. Slow or loaded machines raise it (scripts/test --sanitize sets 120000: the
// sanitized worker compiles several times slower). Time-outs are never cached.
int default_compile_timeout_ms();

struct CompileOptions {
  bool probe = true;      // run the synthetic-input probe
  bool use_cache = true;  // memory + disk cache
  std::string cache_dir;  // empty: $CURRICULLM_CACHE or ~/.cache/curricullm
  int compile_timeout_ms = default_compile_timeout_ms();  // compile worker wall-clock limit
  int probe_timeout_ms = 2000;                            // probe child wall-clock limit
  bool simulate_compiler_crash = false;  // test hook: the worker crashes as a compiler would
};

struct [[nodiscard]] CompileResult {
  bool ok = false;
  RewardKernel kernel;      // valid when ok
  std::string diagnostics;  // clang-style "reward.cpp:L:C: error: ..." lines, for the LLM
  bool cache_hit = false;
  double compile_ms = 0;  // wall time of this call
};

// Thread-safe: the curriculum compiles K candidates concurrently. Never throws for bad source
// (that is a diagnostic); throws std::runtime_error only if the JIT itself cannot start.
CompileResult compile_reward(const Schema& schema, std::string_view source,
                             const CompileOptions& options = {});

// Drops the in-memory cache (kernels already handed out stay valid). The disk cache is kept.
void clear_compile_memory_cache();
// Number of compile workers started by this process so far (a cache hit starts none).
int64_t compile_worker_launches();
// The disk cache folder `options` resolves to ("" when there is none, e.g. HOME unset).
std::string resolve_cache_dir(const CompileOptions& options);

}  // namespace curricullm
