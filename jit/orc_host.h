// The process's ORC LLJIT instance (internal to jit/): links compiled kernel objects and hands
// out their entry points (sandbox layer 4: only allow-listed symbols resolve).
//
// One LLJIT per process, created on first use and never destroyed (kernels may outlive any
// static). Each kernel gets its own JITDylib whose only link partner is a JITDylib of the
// allow-listed math functions (resolved from libm and libmvec, which is loaded on start-up);
// every other external symbol fails to resolve. The owner handle removes the kernel's JITDylib
// (and frees its code) when the last copy of the kernel goes away. Thread-safe.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "core/batch_env.h"

namespace curricullm::jit {

struct LinkedKernel {
  RewardKernelFn fn = nullptr;        // null on failure
  std::shared_ptr<const void> owner;  // keeps the code mapped
  std::string diagnostics;            // "reward.cpp: error: ..." on failure
};

// Links an object defining kKernelSymbol (compiler.h).
LinkedKernel link_kernel_object(std::string_view object);

}  // namespace curricullm::jit
