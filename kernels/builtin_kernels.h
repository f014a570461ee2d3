// Built-in reward kernels: the human-designed (and other reference) rewards, written against the
// reward API and compiled ahead of time by the project's compiler from generated code
// (kernels/kernelgen.cpp). Each keeps its source text so the JIT can build its twin.
#pragma once

#include <span>
#include <string_view>

#include "core/batch_env.h"

namespace curricullm {

struct BuiltinKernel {
  std::string_view name;    // e.g. "ant_human"
  std::string_view env;     // env whose schema it is written against
  std::string_view source;  // the reward snippet (defines reward_curriculum)
  RewardKernelFn fn;        // ahead-of-time compiled kernel
};

std::span<const BuiltinKernel> builtin_kernels();
// nullptr if there is none by that name.
const BuiltinKernel* find_builtin_kernel(std::string_view name);

}  // namespace curricullm
