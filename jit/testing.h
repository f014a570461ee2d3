// Entry points below compile_reward for tests and inspection tools (not for production code).
//
// compile_reward_for_test is compile_reward with single sandbox layers switched off, so that
// each later layer (IR scan, ORC allow-list) can be shown to stop what it must stop on its own,
// with worker hooks that simulate a broken compiler, or without libmvec. It never uses the
// cache.
// inspect_reward returns the optimised IR and the assembly of a snippet (to check that the
// kernel is vectorised).
#pragma once

#include <string>
#include <string_view>

#include "jit/compile.h"
#include "jit/compiler.h"
#include "jit/worker.h"

namespace curricullm::jit {

struct TestSwitches {
  SandboxLayers layers;
  WorkerHooks hooks;
  bool use_libmvec = true;  // see CompileRequest::use_libmvec
};

CompileResult compile_reward_for_test(const Schema& schema, std::string_view source,
                                      const CompileOptions& options, const TestSwitches& switches);

struct KernelListing {
  bool ok = false;
  std::string diagnostics;
  std::string optimized_ir;
  std::string assembly;
};

KernelListing inspect_reward(const Schema& schema, std::string_view source,
                             bool use_libmvec = true);

// The translation unit the JIT compiles for `source` (API include, State, snippet, loop) and the
// snippet's byte range inside it.
CompileRequest make_compile_request(const Schema& schema, std::string_view source);

}  // namespace curricullm::jit
