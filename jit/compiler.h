// The compiler proper, as the compile worker runs it: translation unit text -> object file.
//
// Internal to jit/ (and its tests). No LLVM types cross this header, so the orchestration code
// (compile.cpp, worker.cpp) stays light; the heavy Clang/LLVM code lives in frontend.cpp,
// sandbox_ast.cpp and backend.cpp. compile_translation_unit runs in the forked worker process
// and is single-threaded; it may also run in-process (inspection, tests of single layers).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace curricullm::jit {

// The name the user's snippet has in diagnostics, and the exported kernel symbol.
inline constexpr const char* kSnippetName = "reward.cpp";
inline constexpr const char* kKernelSymbol = "curricullm_reward_kernel";
// Bump whenever a sandbox rule changes: cached kernels compiled under old rules are dropped.
inline constexpr int kSandboxVersion = 2;  // 2: integer division, shifts, float-to-int, __TIME__

// Switches for testing one sandbox layer on its own (production code never turns one off).
struct SandboxLayers {
  bool preprocessor_and_ast_checks = true;
  bool ir_scan = true;
};

struct CompileRequest {
  std::string translation_unit;  // kernel_translation_unit(schema, "reward_api.h", snippet, ...)
  size_t snippet_begin = 0;      // byte range of the user's snippet inside translation_unit
  size_t snippet_end = 0;
  SandboxLayers layers;
  bool want_listing = false;  // also return the optimised IR and the assembly
  // false: vectorised loops keep calling the scalar C library functions (no libmvec), which
  // makes the kernel the bitwise twin of the AOT build (tests use it to show that libmvec is the
  // only difference).
  bool use_libmvec = true;
};

struct CompilerOutput {
  bool ok = false;
  std::string diagnostics;  // clang-style lines (see compile.h)
  std::string object;       // ELF relocatable object defining kKernelSymbol
  std::string optimized_ir;
  std::string assembly;
};

// Initialises the native target once per process; call before forking workers.
void initialize_llvm();
// Everything that changes the generated code besides the source: cc1 flags, pipeline settings,
// LLVM version, target cpu and host features. Part of the cache key.
const std::string& compiler_fingerprint();
// "x86-64 +avx512f,+avx2,..." (the features the code is compiled for).
const std::string& host_target_description();
bool host_has_avx512f();

CompilerOutput compile_translation_unit(const CompileRequest& request);

// The functions compiled code may call: the reward API's math functions (as the C library's
// scalar ones) and their libmvec vector variants. Shared by the IR scan and the ORC resolver.
const std::vector<std::string>& allowed_external_functions();
bool is_allowed_external_function(const std::string& name);

}  // namespace curricullm::jit
