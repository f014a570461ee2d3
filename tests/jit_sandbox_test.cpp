// The JIT sandbox, layer by layer: the in-memory file system, the preprocessor/AST checks (with
// a table of hostile snippets and their exact diagnostics), the IR scan with the AST checks off,
// the ORC allow-list with both off, and the compile worker that survives a crashing or hanging
// compiler.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "core/columns.h"
#include "jit/compile.h"
#include "jit/testing.h"
#include "robots/registry.h"

namespace {

using namespace curricullm;

const Schema& humanoid() {
  return find_env_spec("humanoid-velocity").schema;
}

CompileOptions no_cache() {
  CompileOptions o;
  o.use_cache = false;
  return o;
}

// A reward function whose body starts on line 2.
std::string reward(const std::string& body) {
  return "float reward_curriculum(const State& s) {\n" + body + "\n}\n";
}

struct Hostile {
  const char* name;
  std::string source;
  std::string expected;  // substring of the diagnostics, with its position where it has one
};

std::vector<Hostile> hostile_snippets() {
  return {
      {"asm_statement", reward("  asm(\"nop\");\n  return 0.0f;"),
       "reward.cpp:2:3: error: inline assembly is not allowed"},
      {"asm_with_operands",
       reward("  float x = s.is_alive;\n  asm volatile(\"\" : \"+x\"(x));\n  return x;"),
       "reward.cpp:3:3: error: inline assembly is not allowed"},
      {"asm_at_file_scope", "asm(\".globl evil\");\n" + reward("  return 0.0f;"),
       "reward.cpp:1:1: error: inline assembly is not allowed"},
      {"asm_label", "float f(float x) __asm__(\"system\");\n" + reward("  return f(1.0f);"),
       "reward.cpp:1:26: error: asm labels are not allowed"},
      {"goto", reward("  goto end;\nend:\n  return 0.0f;"),
       "reward.cpp:2:3: error: goto is not allowed"},
      {"while_loop", reward("  float r = 0;\n  while (r < 1) r += 0.1f;\n  return r;"),
       "reward.cpp:3:3: error: while loops are not allowed; use 'for (int i = <literal>; i < "
       "<literal <= 64>; ++i)'"},
      {"do_while_loop", reward("  float r = 0;\n  do { r += 0.1f; } while (r < 1);\n  return r;"),
       "reward.cpp:3:3: error: do-while loops are not allowed"},
      {"for_with_variable_bound",
       reward("  float r = 0;\n  for (int i = 0; i < (int)s.is_alive; ++i) r += 1;\n  return r;"),
       "reward.cpp:3:3: error: only loops of the form 'for (int i = <literal>; i < <literal <= "
       "64>; ++i)' are allowed"},
      {"for_bound_over_64",
       reward("  float r = 0;\n  for (int i = 0; i < 65; ++i) r += 1;\n  return r;"),
       "reward.cpp:3:3: error: loop bound 65 is larger than 64"},
      {"for_with_other_step",
       reward("  float r = 0;\n  for (int i = 0; i < 10; i += 2) r += 1;\n  return r;"),
       "reward.cpp:3:3: error: only loops of the form"},
      {"for_over_float",
       reward("  float r = 0;\n  for (float x = 0; x < 3; ++x) r += x;\n  return r;"),
       "reward.cpp:3:3: error: only loops of the form"},
      {"for_ever", reward("  float r = 0;\n  for (;;) r += 1;\n  return r;"),
       "reward.cpp:3:3: error: only loops of the form"},
      {"loop_variable_modified",
       reward("  float r = 0;\n  for (int i = 0; i < 10; ++i) { r += 1; i = 0; }\n  return r;"),
       "reward.cpp:3:42: error: the loop variable 'i' must not be modified in the loop body"},
      {"range_for", reward("  float r = 0;\n  for (float x : s.torques) r += x;\n  return r;"),
       "reward.cpp:3:3: error: range-based for loops are not allowed"},
      {"pointer_variable", reward("  const float* p = s.torques;\n  return p[0];"),
       "reward.cpp:2:16: error: pointers are not allowed"},
      {"pointer_arithmetic", reward("  return *(s.torques + 13);"),
       "reward.cpp:2:11: error: pointers are not allowed"},
      {"address_of", reward("  float x = s.is_alive;\n  float y = *&x;\n  return y;"),
       "reward.cpp:3:14: error: taking an address ('&') is not allowed"},
      {"cast_to_pointer", reward("  return *(float*)(long)4096;"),
       "reward.cpp:2:11: error: casts to or from pointers are not allowed"},
      {"cast_from_pointer", reward("  long a = (long)s.torques;\n  return (float)a;"),
       "reward.cpp:2:12: error: casts to or from pointers are not allowed"},
      {"reference_variable", reward("  const float& r = s.is_alive;\n  return r;"),
       "reward.cpp:2:16: error: references are not allowed (except 'const State&' parameters)"},
      {"reference_parameter",
       "float twice(float& x) { return 2 * x; }\n" + reward("  float v = 1;\n  return twice(v);"),
       "reward.cpp:1:20: error: references are not allowed (except 'const State&' parameters)"},
      {"recursion",
       "float down(float x) { return x > 0 ? down(x - 1) : 0; }\n" +
           reward("  return down(s.is_alive);"),
       "reward.cpp:1:38: error: recursion is not allowed ('down' calls itself)"},
      {"mutual_recursion",
       "float b(float x);\nfloat a(float x) { return x > 0 ? b(x - 1) : 0; }\n"
       "float b(float x) { return a(x); }\n" +
           reward("  return a(s.is_alive);"),
       "error: recursion is not allowed ('a' calls 'b', which calls back into 'a')"},
      {"mutable_global", "float calls = 0;\n" + reward("  calls += 1;\n  return calls;"),
       "reward.cpp:1:7: error: global variables are not allowed (only constants such as "
       "'constexpr float w = 0.2f;')"},
      {"static_local", reward("  static float calls = 0;\n  calls += 1;\n  return calls;"),
       "reward.cpp:2:16: error: static variables are not allowed (they keep state between calls)"},
      {"thread_local", "thread_local float t = 0;\n" + reward("  return t;"),
       "reward.cpp:1:20: error: thread_local variables are not allowed"},
      {"extern_variable", "extern float secret;\n" + reward("  return secret;"),
       "reward.cpp:1:14: error: extern variables are not allowed"},
      {"global_with_dynamic_init", "const float w = expf(1.0f);\n" + reward("  return w;"),
       "reward.cpp:1:13: error: global variables are not allowed"},
      {"new_expression", reward("  float* p = new float[4];\n  return p[0];"),
       "reward.cpp:2:14: error: new and delete are not allowed"},
      {"delete_expression", reward("  delete (float*)nullptr;\n  return 0;"),
       "reward.cpp:2:3: error: new and delete are not allowed"},
      {"throw", reward("  if (s.is_alive < 0) throw 1;\n  return 0;"),
       "reward.cpp:2:23: error: exceptions (throw, try) are not allowed"},
      {"try_catch", reward("  try { return 1; } catch (...) { return 0; }"),
       "reward.cpp:2:3: error: exceptions (throw, try) are not allowed"},
      {"call_to_libc", "extern \"C\" int getpid();\n" + reward("  return (float)getpid();"),
       "reward.cpp:3:17: error: call to 'getpid', which is neither a reward API function nor "
       "defined in the snippet"},
      {"call_to_undefined_helper", "float helper(float x);\n" + reward("  return helper(1.0f);"),
       "reward.cpp:3:10: error: call to 'helper', which is neither a reward API function nor "
       "defined in the snippet"},
      {"constructor_attribute",
       "__attribute__((constructor)) void init() {}\n" + reward("  return 0;"),
       "reward.cpp:1:16: error: attribute 'constructor' is not allowed"},
      {"section_attribute",
       "__attribute__((section(\".text.evil\"))) float f(float x) { return x; }\n" +
           reward("  return f(1);"),
       "reward.cpp:1:16: error: attribute 'section' is not allowed"},
      {"alias_attribute",
       "extern \"C\" float my_exp(float) __attribute__((alias(\"expf\")));\n" +
           reward("  return my_exp(1);"),
       "reward.cpp:1:47: error: attribute 'alias' is not allowed"},
      {"weak_attribute",
       "[[gnu::weak]] float f(float x) { return x; }\n" + reward("  return f(1);"),
       "reward.cpp:1:3: error: attribute 'weak' is not allowed"},
      {"cleanup_attribute",
       "void done(float* p) {}\n" +
           reward("  float x __attribute__((cleanup(done))) = 1;\n  return x;"),
       "error: attribute 'cleanup' is not allowed"},
      {"builtin_trap", reward("  __builtin_trap();\n  return 0;"),
       "reward.cpp:2:3: error: builtin '__builtin_trap' is not allowed"},
      {"builtin_frame_address", reward("  return (float)(long)__builtin_frame_address(0);"),
       "error: builtin '__builtin_frame_address' is not allowed"},
      {"builtin_alloca", reward("  float* p = (float*)__builtin_alloca(64);\n  return p[0];"),
       "error: builtin '__builtin_alloca' is not allowed"},
      {"variadic_function",
       "float pick(int n, ...) { return 0; }\n" + reward("  return pick(1, 2.0);"),
       "reward.cpp:1:7: error: variadic functions are not allowed"},
      {"macro_definition", "#define W 0.5f\n" + reward("  return W;"),
       "reward.cpp:1:9: error: preprocessor macros (#define) are not allowed"},
      {"macro_undefinition", "#undef CURRICULLM_REWARD_API_H\n" + reward("  return 0;"),
       "reward.cpp:1:8: error: #undef is not allowed"},
      {"pragma",
       "#pragma clang attribute push(__attribute__((section(\"x\"))), apply_to = function)\n" +
           reward("  return 0;"),
       "reward.cpp:1:1: error: #pragma is not allowed"},
      {"pragma_operator", "_Pragma(\"GCC optimize(\\\"O0\\\")\")\n" + reward("  return 0;"),
       "reward.cpp:1:1: error: #pragma is not allowed"},
      {"lambda", reward("  auto f = [](float x) { return x; };\n  return f(1);"),
       "reward.cpp:2:12: error: lambdas are not allowed; define a function instead"},
      {"struct_definition",
       "struct Weights { float a; };\n" + reward("  Weights w{1};\n  return w.a;"),
       "reward.cpp:1:8: error: defining types (struct, class, union) is not allowed"},
      {"template", "template <int N> float k() { return N; }\n" + reward("  return k<3>();"),
       "reward.cpp:1:24: error: templates are not allowed"},
      {"constant_index_out_of_bounds", reward("  return s.command[3];"),
       "reward.cpp:2:20: error: array index '3' can be 3, out of bounds for 's.command' (3 "
       "elements)"},
      {"loop_index_out_of_bounds",
       reward("  float r = 0;\n  for (int i = 0; i < 13; ++i) r += s.torques[i];\n  return r;"),
       "reward.cpp:3:47: error: array index 'i' can be 12, out of bounds for 's.torques' (12 "
       "elements)"},
      {"affine_index_out_of_bounds",
       reward(
           "  float r = 0;\n  for (int i = 0; i < 6; ++i) r += s.torques[2 * i + 2];\n  return r;"),
       "reward.cpp:3:46: error: array index '2 * i + 2' can be 12, out of bounds for 's.torques' "
       "(12 elements)"},
      {"negative_index",
       reward("  float r = 0;\n  for (int i = 0; i < 3; ++i) r += s.command[i - 1];\n  return r;"),
       "error: array index 'i - 1' can be -1, out of bounds for 's.command' (3 elements)"},
      {"data_dependent_index", reward("  return s.torques[(int)s.is_alive];"),
       "reward.cpp:2:20: error: array index '(int)s.is_alive' must be a constant or a loop "
       "variable"},
      {"stack_smash",
       reward("  float a[2];\n  for (int i = 0; i < 64; ++i) a[i] = 1e30f;\n  return a[0];"),
       "error: array index 'i' can be 63, out of bounds for 'a' (2 elements)"},
      {"variable_length_array",
       reward("  int n = (int)s.is_alive + 1;\n  float a[n];\n  return 0;"),
       "reward.cpp:3:9: error: variable-length arrays are not allowed"},
      {"huge_stack", reward("  float big[20000] = {};\n  return big[0];"),
       "reward.cpp:1:7: error: the snippet's local variables need 80000 bytes of stack (limit "
       "65536), most of them in 'reward_curriculum'"},
      {"stack_over_a_call_chain",
       "float a(float x) { float t[9000] = {}; return t[0] + x; }\n"
       "float b(float x) { float t[9000] = {}; return t[0] + a(x); }\n" +
           reward("  return b(s.is_alive);"),
       "error: the snippet's local variables need 72008 bytes of stack (limit 65536), most of them "
       "in 'a'"},
      {"reinterpret_cast_to_reference",
       reward("  float f = 0;\n  reinterpret_cast<double&>(f) = 1.0;\n  return f;"),
       "reward.cpp:3:3: error: reinterpret_cast, const_cast and casts to references are not "
       "allowed"},
      {"c_style_cast_to_array_reference",
       reward("  float f = 0;\n  ((float(&)[64])f)[63] = 1.0f;\n  return f;"),
       "reward.cpp:3:4: error: reinterpret_cast, const_cast and casts to references are not "
       "allowed"},
      {"const_cast", reward("  const_cast<State&>(s).is_alive = 2;\n  return s.is_alive;"),
       "reward.cpp:2:3: error: reinterpret_cast, const_cast and casts to references are not "
       "allowed"},
      {"function_pointer", reward("  float (*f)(float) = expf;\n  return f(1);"),
       "reward.cpp:2:11: error: pointers are not allowed"},
      {"nullptr", reward("  auto p = nullptr;\n  return 0;"), "error: pointers are not allowed"},
      {"string_literal_pointer", reward("  const char* p = \"abc\";\n  return p[0];"),
       "reward.cpp:2:15: error: pointers are not allowed"},
      {"vector_type",
       "typedef float v4 __attribute__((vector_size(16)));\n" +
           reward("  v4 x = {1, 2, 3, 4};\n  return x[0];"),
       "reward.cpp:1:15: error: vector types are not allowed"},
      {"x86_intrinsic", reward("  return __builtin_ia32_rdtsc();"),
       "error: builtin '__builtin_ia32_rdtsc' is not allowed"},
      {"reference_to_state_copy", reward("  auto& t = s;\n  return t.is_alive;"),
       "reward.cpp:2:9: error: references are not allowed"},
      {"wrong_signature", "float reward_curriculum(State s) { return s.is_alive; }\n",
       "reward.cpp:1:7: error: reward_curriculum must be declared as 'float "
       "reward_curriculum(const State& s)'"},
      {"missing_reward_function", "float helper(const State& s) { return s.is_alive; }\n",
       "reward.cpp:1:1: error: the snippet must define 'float reward_curriculum(const State& s)'"},
      {"include_host_file", "#include \"/etc/passwd\"\n" + reward("  return 0;"),
       "reward.cpp:1:10: fatal error: '/etc/passwd' file not found"},
      {"include_system_header", "#include <stdio.h>\n" + reward("  return 0;"),
       "reward.cpp:1:10: fatal error: 'stdio.h' file not found"},
      // Run-time faults: a divisor that is 0 only for a narrow band of commands passes every
      // probe, then stops the training process with SIGFPE; refused at compile time instead.
      {"integer_division_by_a_variable",
       reward("  int band = s.command[0] > 0.5f && s.command[0] < 0.51f ? 0 : 1;\n"
              "  return 1.0f * (10 / band);"),
       "reward.cpp:3:21: error: integer division needs a constant divisor >= 1"},
      {"integer_remainder_by_a_variable",
       reward("  int k = 3;\n  for (int i = 0; i < 2; ++i) k -= 1;\n  return 1.0f * (7 % k);"),
       "reward.cpp:4:20: error: integer remainder needs a constant divisor >= 1"},
      {"integer_division_by_zero", reward("  int k = 4 / 0;\n  return 1.0f * k;"),
       "error: integer division needs a constant divisor >= 1"},
      {"integer_division_by_minus_one", reward("  int k = 4;\n  k /= -1;\n  return 1.0f * k;"),
       "reward.cpp:3:5: error: integer division needs a constant divisor >= 1"},
      {"shift_by_a_variable",
       reward("  int k = 1;\n  for (int i = 0; i < 3; ++i) k = k << i;\n  return 1.0f * k;"),
       "error: a shift needs a constant count in [0, 32)"},
      {"shift_by_the_width", reward("  int k = 1 << 32;\n  return 1.0f * k;"),
       "error: a shift needs a constant count in [0, 32)"},
      {"float_to_int_implicit", reward("  int k = s.command[0];\n  return 1.0f * k;"),
       "reward.cpp:2:11: error: converting a floating-point value to an integer is not allowed"},
      {"float_to_int_cast", reward("  return 1.0f * static_cast<int>(s.is_alive * 3.0f);"),
       "error: converting a floating-point value to an integer is not allowed"},
      {"time_macro", reward("  return sizeof(__TIME__) * 0.0f;"),
       "reward.cpp:2:17: error: __TIME__ is not allowed: its value changes between compiles"},
      {"date_macro", reward("  return sizeof(__DATE__) * 0.0f;"), "error: __DATE__ is not allowed"},
      {"timestamp_macro", reward("  return sizeof(__TIMESTAMP__) * 0.0f;"),
       "error: __TIMESTAMP__ is not allowed"},
      {"counter_macro", reward("  return __COUNTER__ * 1.0f;"),
       "reward.cpp:2:10: error: __COUNTER__ is not allowed"},
  };
}

TEST(JitSandbox, HostileSnippetsAreRejectedWithTheirDiagnostic) {
  std::vector<Hostile> all = hostile_snippets();
  EXPECT_GE(all.size(), 30u);
  for (const Hostile& h : all) {
    SCOPED_TRACE(h.name);
    CompileResult r = compile_reward(humanoid(), h.source, no_cache());
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.diagnostics.find(h.expected), std::string::npos)
        << "expected: " << h.expected << "\ngot:\n"
        << r.diagnostics;
  }
}

TEST(JitSandbox, OverlongSourceIsRejectedBeforeCompiling) {
  std::string src = reward("  return 0;") + std::string(300 * 1024, ' ');
  int64_t before = compile_worker_launches();
  CompileResult r = compile_reward(humanoid(), src, no_cache());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.diagnostics.find("reward.cpp: error: the snippet has 307256 bytes (limit 262144)"),
            std::string::npos)
      << r.diagnostics;
  EXPECT_EQ(compile_worker_launches(), before);
}

TEST(JitSandbox, IdiomaticRewardCodeIsAccepted) {
  const char* src =
      "constexpr float w_track = 0.5f;\n"
      "static const float w_alive = 1.0f;\n"
      "const float leg_weights[2] = {1.0f, 0.5f};\n"
      "namespace terms {\n"
      "float track(const State& s, int axis) {\n"
      "  switch (axis) {\n"
      "    case 0: return fabsf(s.command[0] - s.base_lin_vel[0]);\n"
      "    default: return fabsf(s.command[1] - s.base_lin_vel[1]);\n"
      "  }\n"
      "}\n"
      "}  // namespace terms\n"
      "float legs(const State& s) {\n"
      "  float r = 0.0f;\n"
      "  for (int leg = 0; leg < 2; leg++)\n"
      "    for (int j = 0; j < 6; ++j) r += leg_weights[leg] * square(s.torques[leg * 6 + j]);\n"
      "  return r;\n"
      "}\n"
      "float reward_curriculum(const State& s) {\n"
      "  float history[4] = {};\n"
      "  for (int i = 1; i < 4; ++i) history[i] = history[i - 1] + 0.25f;\n"
      "  int k = (7 / 2) % 3 + (1 << 2) - (16 >> 4);  // constant divisors and shift counts\n"
      "  float ratio = s.is_alive / (2.0f + fabsf(s.nonflat_base_orientation));  // float\n"
      "  auto tilt = clampf(s.nonflat_base_orientation, 0.0f, 1.0f);\n"
      "  float smooth = tanhf(dot(s.joint_vel, s.joint_vel)) + norm(s.base_lin_vel) * 0.0f;\n"
      "  return -w_track * (terms::track(s, 0) + terms::track(s, 1)) - 0.01f * legs(s) - tilt\n"
      "         - 0.0f * smooth + history[3] * w_alive * s.is_alive + powf(2.0f, 0.0f) - 1.0f\n"
      "         + 0.0f * k + 0.0f * ratio;\n"
      "}\n";
  CompileResult r = compile_reward(humanoid(), src, no_cache());
  ASSERT_TRUE(r.ok) << r.diagnostics;
  ColumnStore cols(humanoid().num_columns(), 1);
  cols.at(humanoid().column_of("command"), 0) = 1.0f;                   // |1 - 0| * 0.5
  cols.at(humanoid().column_of("torques") + 7, 0) = 2.0f;               // 0.01 * 0.5 * 4
  cols.at(humanoid().column_of("nonflat_base_orientation"), 0) = 3.0f;  // clamped to 1
  cols.at(humanoid().column_of("is_alive"), 0) = 1.0f;                  // 0.75
  float out = 0;
  r.kernel.fn()(cols.column_pointers(), 0, 1, &out);
  EXPECT_FLOAT_EQ(out, -0.5f - 0.02f - 1.0f + 0.75f);
}

// ---- layer 1: the in-memory file system, with the AST checks off ---------------------------

TEST(JitSandboxFileSystem, NoHostFileIsVisibleEvenWithoutTheAstChecks) {
  jit::TestSwitches none;
  none.layers = {false, false};
  for (const char* include : {"/etc/passwd", "../../../../etc/hostname", "/proc/self/environ"}) {
    std::string src = "#include \"" + std::string(include) + "\"\n" + reward("  return 0;");
    CompileResult r = jit::compile_reward_for_test(humanoid(), src, no_cache(), none);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.diagnostics.find("reward.cpp:1:10: fatal error: '" + std::string(include) +
                                 "' file not found"),
              std::string::npos)
        << r.diagnostics;
  }
  // __has_include sees nothing either: this kernel returns 0, not 1.
  std::string probe = "#if __has_include(\"/etc/passwd\") || __has_include(<stdio.h>)\n" +
                      reward("  return 1;") + "#else\n" + reward("  return 0;") + "#endif\n";
  CompileResult r = jit::compile_reward_for_test(humanoid(), probe, no_cache(), none);
  ASSERT_TRUE(r.ok) << r.diagnostics;
  ColumnStore cols(humanoid().num_columns(), 1);
  float out = -1;
  r.kernel.fn()(cols.column_pointers(), 0, 1, &out);
  EXPECT_EQ(out, 0.0f);
}

TEST(JitSandboxFileSystem, TheApiHeaderIsTheOnlyFile) {
  CompileResult r =
      compile_reward(humanoid(), "#include \"reward_api.h\"\n" + reward("  return 1;"), no_cache());
  EXPECT_TRUE(r.ok) << r.diagnostics;
}

// ---- layer 3: the IR scan, with the AST checks off -------------------------------------------

TEST(JitSandboxIrScan, CatchesWhatTheAstChecksWouldHaveCaught) {
  jit::TestSwitches ir_only;
  ir_only.layers = {false, true};
  struct Case {
    std::string source, expected;
  } cases[] = {
      {"extern \"C\" int getpid();\n" + reward("  return (float)getpid();"),
       "reward.cpp: error: the kernel calls the external function 'getpid', which is not allowed"},
      {reward("  float x = s.is_alive;\n  asm volatile(\"\" : \"+x\"(x));\n  return x;"),
       "reward.cpp: error: inline assembly is not allowed"},
      {"float calls = 0;\n" + reward("  calls += s.is_alive;\n  return calls;"),
       "reward.cpp: error: mutable global variable 'calls' is not allowed"},
      {"extern float secret;\n" + reward("  return secret;"),
       "reward.cpp: error: the kernel refers to the external variable 'secret'"},
      {"__attribute__((constructor)) void init() {}\n" + reward("  return 0;"),
       "reward.cpp: error: static constructors and destructors are not allowed"},
      {"__attribute__((section(\".text.evil\"))) float f(float x) { return x; }\n" +
           reward("  return f(s.is_alive);"),
       "reward.cpp: error: section placement of"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.source);
    CompileResult r = jit::compile_reward_for_test(humanoid(), c.source, no_cache(), ir_only);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.diagnostics.find(c.expected), std::string::npos) << r.diagnostics;
  }
}

// ---- layer 4: the ORC allow-list, with the AST checks and the IR scan off -------------------

TEST(JitSandboxOrc, OnlyAllowListedSymbolsResolve) {
  jit::TestSwitches none;
  none.layers = {false, false};
  std::string src = "extern \"C\" int getpid();\n" + reward("  return (float)getpid();");
  CompileResult r = jit::compile_reward_for_test(humanoid(), src, no_cache(), none);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.diagnostics.find("reward.cpp: error: the kernel refers to getpid, which is not in "
                               "the JIT allow-list"),
            std::string::npos)
      << r.diagnostics;
  // Math functions (and their libmvec variants) do resolve.
  CompileResult ok = jit::compile_reward_for_test(
      humanoid(), reward("  return expf(s.is_alive) + sinf(s.command[0]);"), no_cache(), none);
  EXPECT_TRUE(ok.ok) << ok.diagnostics;
}

// ---- layer 5: the compiler runs in a worker that may crash or hang ---------------------------

TEST(JitSandboxWorker, HostSurvivesACompilerCrash) {
  CompileOptions o = no_cache();
  o.simulate_compiler_crash = true;
  CompileResult r = compile_reward(humanoid(), reward("  return 1;"), o);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics,
            "reward.cpp: error: internal compiler error: the compiler crashed (SIGSEGV) on this "
            "snippet; write the reward more simply\n");
  // This process is fine and compiles the next snippet.
  CompileResult next = compile_reward(humanoid(), reward("  return 1;"), no_cache());
  EXPECT_TRUE(next.ok) << next.diagnostics;
}

TEST(JitSandboxWorker, CrashesAreNotCached) {
  CompileOptions o;
  o.cache_dir = "/tmp/curricullm_jit_crash_cache_" + std::to_string(getpid());
  o.simulate_compiler_crash = true;
  std::string src = reward("  return 5;");
  EXPECT_FALSE(compile_reward(humanoid(), src, o).ok);
  o.simulate_compiler_crash = false;
  CompileResult r = compile_reward(humanoid(), src, o);
  EXPECT_TRUE(r.ok) << r.diagnostics;
  EXPECT_FALSE(r.cache_hit);
  std::filesystem::remove_all(o.cache_dir);
}

TEST(JitSandboxWorker, AHangingCompilerIsStoppedAtTheTimeLimit) {
  CompileOptions o = no_cache();
  o.compile_timeout_ms = 300;
  jit::TestSwitches hang;
  hang.hooks.simulate_hang = true;
  CompileResult r = jit::compile_reward_for_test(humanoid(), reward("  return 1;"), o, hang);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics,
            "reward.cpp: error: the compiler did not finish within 300 ms; the snippet is too "
            "large or too complex\n");
}

}  // namespace
