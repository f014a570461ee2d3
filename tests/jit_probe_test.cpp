// The JIT's kernel probe: a new kernel runs on synthetic inputs in a forked child before use;
// NaN/Inf rewards, integer division by zero, crashes and over-long runs are rejected with a
// sentence the LLM can act on, and the caller survives all of them.
#include <gtest/gtest.h>

#include <string>

#include "jit/compile.h"
#include "jit/probe.h"
#include "jit/testing.h"
#include "robots/registry.h"

namespace {

using namespace curricullm;

const Schema& humanoid() {
  return find_env_spec("humanoid-velocity").schema;
}

CompileResult compile(const std::string& body, int probe_timeout_ms = 2000) {
  CompileOptions o;
  o.use_cache = false;
  o.probe_timeout_ms = probe_timeout_ms;
  return compile_reward(humanoid(), "float reward_curriculum(const State& s) {\n" + body + "\n}\n",
                        o);
}

TEST(JitProbe, NanRewardIsRejectedWithAnExampleInput) {
  CompileResult r = compile("  return sqrtf(-1.0f - fabsf(s.is_alive));");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics,
            "reward.cpp: error: reward is NaN for some inputs (e.g. all variables = 0)\n");
}

TEST(JitProbe, NanOnRandomInputsNamesTheValues) {
  // Fine at 0, 1 and -1; NaN where base_height_diff < -1.5.
  CompileResult r = compile("  return logf(s.base_height_diff + 1.5f);");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(
      r.diagnostics.rfind("reward.cpp: error: reward is NaN for some inputs (e.g. command = {", 0),
      0u)
      << r.diagnostics;
  EXPECT_NE(r.diagnostics.find("base_height_diff = -"), std::string::npos) << r.diagnostics;
}

TEST(JitProbe, InfiniteRewardIsRejected) {
  CompileResult r = compile("  return 1.0f / s.is_alive;");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics,
            "reward.cpp: error: reward is +Inf for some inputs (e.g. all variables = 0)\n");
}

// The AST checks refuse a variable integer divisor (tests/jit_sandbox_test.cpp); the probe is
// the layer behind them: with those checks off it still catches the SIGFPE.
TEST(JitProbe, IntegerDivisionByZeroIsCaught) {
  const char* body = "  int n = (int)s.is_alive;\n  return (float)(7 / n);";
  EXPECT_NE(compile(body).diagnostics.find("integer division needs a constant divisor"),
            std::string::npos);
  jit::TestSwitches layers;
  layers.layers.preprocessor_and_ast_checks = false;
  CompileOptions o;
  o.use_cache = false;
  CompileResult r = jit::compile_reward_for_test(
      humanoid(), std::string("float reward_curriculum(const State& s) {\n") + body + "\n}\n", o,
      layers);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics,
            "reward.cpp: error: integer division by zero (SIGFPE) in reward_curriculum (e.g. all "
            "variables = 0)\n");
  // The caller survived and compiles the next kernel.
  EXPECT_TRUE(compile("  return s.is_alive;").ok);
}

TEST(JitProbe, AnEndlessKernelIsStoppedAtTheTimeLimit) {
  CompileResult r = compile(
      "  float r = s.is_alive;\n"
      "  for (int a = 0; a < 64; ++a)\n"
      "    for (int b = 0; b < 64; ++b)\n"
      "      for (int c = 0; c < 64; ++c)\n"
      "        for (int d = 0; d < 64; ++d) r = sinf(r + 1.0f);\n"
      "  return r;",
      300);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics,
            "reward.cpp: error: reward_curriculum did not finish within 300 ms on 80 probe "
            "inputs; it does too much work per env\n");
}

TEST(JitProbe, AKernelTooSlowPerEnvIsRejected) {
  CompileResult r = compile(
      "  float r = s.is_alive;\n"
      "  for (int a = 0; a < 64; ++a)\n"
      "    for (int b = 0; b < 64; ++b)\n"
      "      for (int c = 0; c < 64; ++c) r = sinf(r + 1.0f);\n"
      "  return r;",
      20000);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics.rfind("reward.cpp: error: reward_curriculum is too slow: ", 0), 0u)
      << r.diagnostics;
  EXPECT_NE(r.diagnostics.find("us of CPU per env on the probe inputs (limit 50 us)"),
            std::string::npos)
      << r.diagnostics;
}

TEST(JitProbe, HealthyKernelsPassAndTheProbeCanBeSwitchedOff) {
  EXPECT_TRUE(compile("  return -fabsf(s.command[0] - s.base_lin_vel[0]) + s.is_alive;").ok);
  CompileOptions o;
  o.use_cache = false;
  o.probe = false;
  CompileResult r = compile_reward(
      humanoid(), "float reward_curriculum(const State& s) { return 1.0f / s.is_alive; }", o);
  EXPECT_TRUE(r.ok) << r.diagnostics;  // unprobed: the caller takes the risk
}

}  // namespace
