// Test-side checks of reward snippets against the JIT sandbox rules (DESIGN.md), used on the
// builtin designer's rewards and on the hand-written transcript's rewards:
//  - sandbox_violations: a token-level lint (no while/do/goto/asm/static/extern/#, no std::, no
//    pointers or references other than `const State&`, no globals, `for` only as
//    `for (int i = <lit>; i < <lit <= 64>; ++i)`, calls only to reward API functions, helper
//    functions defined in the snippet, and `reward_curriculum` defined). Returns "" or the
//    problems, one per line.
//  - compile_snippets: compiles every snippet against the real reward_api.h and the env's
//    generated State (each in its own namespace, one translation unit, -fsyntax-only with the
//    build's C++ compiler). Returns "" or the compiler's output.
// The JIT's sandbox (jit/sandbox.h) enforces the rules for real; these make sure the texts we ship
// obey them.
#pragma once

#include <string>
#include <vector>

#include "core/schema.h"

namespace curricullm::testing {

std::string sandbox_violations(const std::string& source);
std::string compile_snippets(const Schema& schema, const std::vector<std::string>& sources);

}  // namespace curricullm::testing
