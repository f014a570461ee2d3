// Clang front end of the reward JIT (internal to jit/): a translation unit held in memory ->
// unoptimised LLVM IR, with the sandbox's file-system, preprocessor and AST layers applied.
//
// The only files clang can see are an in-memory /sandbox/kernel.cpp (the translation unit) and
// /sandbox/reward_api.h; there is no other file system, no system or builtin include directory.
// Diagnostics are rendered as `reward.cpp:LINE:COL: error: ...` for the user's snippet; those
// that fall into the generated wrapper are summarised as one line about the snippet's shape.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "jit/compiler.h"

namespace llvm {
class LLVMContext;
class Module;
}  // namespace llvm

namespace curricullm::jit {

// The cc1 arguments (front end + target), without the input file.
const std::vector<std::string>& frontend_arguments();

// Returns the module, or nullptr with `diagnostics` set. The module carries the -O3 function
// attributes but has not been optimised (the back end runs the pipeline).
std::unique_ptr<llvm::Module> run_frontend(const CompileRequest& request,
                                           llvm::LLVMContext& context, std::string& diagnostics);

// Host target, computed once (backend.cpp): target cpu and "+feature"/"-feature" flags.
const std::string& host_cpu_name();
const std::vector<std::string>& host_feature_flags();

}  // namespace curricullm::jit
