// The sandbox's preprocessor and AST layer (internal to jit/): checks the user's snippet after
// parsing and reports violations as clang errors at their line:column in reward.cpp.
//
// Only declarations that start inside the snippet's byte range of the main file are checked;
// the generated State struct, the SoA loop and the API header are trusted. Rules (each error
// text names the construct): no inline asm or asm labels, no goto/labels, no while/do/range-for,
// loops only `for (int i = <lit>; i < <lit <= 64>; ++i)` (or i++) with i unmodified, no pointers,
// address-of, pointer casts, references other than `const State&` parameters, no recursion, no
// mutable globals, statics or thread_locals (immutable constants are allowed), no new/delete,
// throw/try, lambdas, templates or user-defined types, calls only to the API header's functions,
// functions defined in the snippet and allow-listed __builtin_*, only harmless attributes, no
// variadic functions, VLAs, vector or complex types; array indices must provably stay in
// bounds (constants or loop variables combined with constants by + - * / %); no
// reinterpret_cast, const_cast or casts to references; at most 64 KiB of locals in all functions
// together (with no recursion, a bound on any call chain's stack); `float reward_curriculum(const
// State& s)` must be defined. The preprocessor rejects #define, #undef and #pragma inside the
// snippet.
#pragma once

#include <cstddef>
#include <memory>

namespace clang {
class ASTConsumer;
class CompilerInstance;
}  // namespace clang

namespace curricullm::jit {

struct SnippetRange {
  size_t begin = 0, end = 0;  // byte offsets of the snippet in the main file
};

// Filled by the checker; read by the diagnostics renderer.
struct SandboxFindings {
  bool reward_function_reported = false;  // missing or wrong reward_curriculum was reported
};

// Installs the preprocessor callbacks on ci's preprocessor and returns the AST consumer that
// runs the checks at the end of the translation unit (before code generation).
std::unique_ptr<clang::ASTConsumer> make_sandbox_checker(clang::CompilerInstance& ci,
                                                         SnippetRange range,
                                                         SandboxFindings& findings);

}  // namespace curricullm::jit
