// Code generation from a schema: the `State` struct reward code sees, and the SoA loop around a
// reward function. The JIT and the ahead-of-time build use these same texts, so a JIT kernel and
// its AOT twin differ only in the compiler.
//
// Generated kernel signature (RewardKernelFn):
//   extern "C" void SYMBOL(const float* const* columns, long begin, long end, float* reward)
// For each env i in [begin, end) it loads State from column c at row i (times the column's
// view factor where the schema is a protocol's view, Schema::view_factor), calls the inlined
// reward_curriculum and stores reward[i]. Envs run in chunks of 64; a last partial chunk runs on
// a copy padded to 64 rows, so every env goes through the same (vector) code and an env's reward
// does not depend on the block boundaries (libmvec and scalar libm round differently).
#pragma once

#include <string>

#include "core/schema.h"

namespace curricullm {

// `struct State { float command[3]; ...; float is_alive; };` with one comment per field.
std::string state_struct_source(const Schema& schema);
// The extern "C" loop over [begin, end) calling reward_curriculum(const State&).
std::string kernel_loop_source(const Schema& schema, const std::string& symbol);
// The internal (static, C-named) row loop that kernel_loop_source's `symbol` calls: the loop
// the reward is inlined into and vectorised in.
std::string kernel_rows_symbol(const std::string& symbol);
// A complete translation unit: include of the API header, State, `#line 1 "snippet_name"`, the
// snippet, and the loop. `api_include` is the path in the #include directive.
std::string kernel_translation_unit(const Schema& schema, const std::string& api_include,
                                    const std::string& snippet, const std::string& snippet_name,
                                    const std::string& symbol);
// The API header's text (embedded at build time).
const std::string& reward_api_header_text();

}  // namespace curricullm
