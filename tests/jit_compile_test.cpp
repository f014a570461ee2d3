// The reward JIT: JIT kernels equal their AOT twins, are vectorised for the host, report
// diagnostics at the user's line:column, and are cached in memory and on disk.
#include <gtest/gtest.h>

#include <dlfcn.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include "core/batch_env.h"
#include "core/columns.h"
#include "core/io.h"
#include "core/rng.h"
#include "jit/compile.h"
#include "jit/testing.h"
#include "kernels/builtin_kernels.h"
#include "robots/registry.h"

namespace {

using namespace curricullm;

const Schema& humanoid() {
  return find_env_spec("humanoid-velocity").schema;
}

std::string temp_dir() {
  char path[] = "/tmp/curricullm_jit_test_XXXXXX";
  EXPECT_NE(mkdtemp(path), nullptr);
  return path;
}

ColumnStore random_states(const Schema& schema, int rows, uint64_t seed) {
  ColumnStore cols(schema.num_columns(), rows);
  Rng rng(seed, 3);
  for (int c = 0; c < schema.num_columns(); ++c)
    for (int r = 0; r < rows; ++r) cols.at(c, r) = rng.uniform(-2.0f, 2.0f);
  return cols;
}

std::vector<float> run(RewardKernelFn fn, const ColumnStore& cols) {
  std::vector<float> out(cols.num_rows());
  fn(cols.column_pointers(), 0, cols.num_rows(), out.data());
  return out;
}

// Distance in units in the last place (adjacent floats are 1 apart).
int64_t ulp_distance(float a, float b) {
  auto ordered = [](float x) {
    int32_t i;
    std::memcpy(&i, &x, 4);
    return i < 0 ? int64_t(INT32_MIN) - i : int64_t(i);
  };
  return std::llabs(ordered(a) - ordered(b));
}

CompileOptions no_cache() {
  CompileOptions o;
  o.use_cache = false;
  return o;
}

// The JIT and the AOT build compile one text with the same floating-point rules, so with the
// scalar C library math calls (no libmvec) the JIT kernel is the AOT kernel's bitwise twin.
TEST(JitCompile, EveryBuiltinRewardIsTheBitwiseTwinOfItsAotKernelWithScalarMath) {
  ASSERT_GE(builtin_kernels().size(), 2u);
  jit::TestSwitches scalar_math;
  scalar_math.use_libmvec = false;
  for (const BuiltinKernel& k : builtin_kernels()) {
    SCOPED_TRACE(std::string(k.name));
    const Schema& schema = find_env_spec(std::string(k.env)).schema;
    CompileResult jit = jit::compile_reward_for_test(schema, k.source, no_cache(), scalar_math);
    ASSERT_TRUE(jit.ok) << jit.diagnostics;
    ColumnStore cols = random_states(schema, 1013, 11);
    std::vector<float> a = run(jit.kernel.fn(), cols), b = run(k.fn, cols);
    for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(ulp_distance(a[i], b[i]), 0) << i;
  }
}

// The production kernel: bitwise equal where its code calls no libmvec function. Where it does,
// libmvec is the only difference (previous test), and glibc's libmvec results are up to 3 ulp
// (expf) from libm's (next test). ant_human weights its two expf terms (values in (0, 1]) by 1
// and 0.5, so its reward may move by 4.5 ulp(1) plus a few differently rounded additions: the
// bound is 8 ulp of max(|reward|, 1).
TEST(JitCompile, EveryBuiltinRewardMatchesItsAotTwin) {
  for (const BuiltinKernel& k : builtin_kernels()) {
    SCOPED_TRACE(std::string(k.name));
    const Schema& schema = find_env_spec(std::string(k.env)).schema;
    CompileResult jit = compile_reward(schema, k.source, no_cache());
    ASSERT_TRUE(jit.ok) << jit.diagnostics;
    jit::KernelListing listing = jit::inspect_reward(schema, k.source);
    ASSERT_TRUE(listing.ok) << listing.diagnostics;
    bool uses_libmvec = listing.optimized_ir.find("@_ZGV") != std::string::npos;
    ColumnStore cols = random_states(schema, 1013, 11);
    std::vector<float> a = run(jit.kernel.fn(), cols), b = run(k.fn, cols);
    for (size_t i = 0; i < a.size(); ++i) {
      ASSERT_TRUE(std::isfinite(a[i])) << i;
      if (!uses_libmvec) {
        ASSERT_EQ(ulp_distance(a[i], b[i]), 0) << i;
      } else {
        float scale = std::max(std::fabs(b[i]), 1.0f);
        ASSERT_LE(std::fabs(a[i] - b[i]), 8.0f * (std::nextafter(scale, 2 * scale) - scale))
            << i << ": " << a[i] << " vs " << b[i];
      }
    }
  }
}

using Vector16 = __attribute__((vector_size(64))) float;

__attribute__((target("avx512f"))) void call16(void* fn, const float* x, float* y) {
  Vector16 v;
  std::memcpy(&v, x, 64);
  Vector16 r = reinterpret_cast<Vector16 (*)(Vector16)>(fn)(v);
  std::memcpy(y, &r, 64);
}

__attribute__((target("avx512f"))) void call16(void* fn, const float* x, const float* y, float* z) {
  Vector16 a, b;
  std::memcpy(&a, x, 64);
  std::memcpy(&b, y, 64);
  Vector16 r = reinterpret_cast<Vector16 (*)(Vector16, Vector16)>(fn)(a, b);
  std::memcpy(z, &r, 64);
}

// How far glibc's AVX-512 libmvec variants (what vectorised JIT kernels call) are from the scalar
// libm functions (what the AOT kernels call), in ulp, over the ranges rewards use. The issue
// asked for <= 1 ulp; glibc 2.36's libmvec does not give that (expf is > 1 ulp away for ~6% of
// inputs, logf for ~4% in [0.1, 10]), so the bounds here are the measured ones.
TEST(JitCompile, LibmvecVariantsTheJitCallsStayCloseToLibm) {
  if (!jit::host_has_avx512f()) GTEST_SKIP() << "host has no avx512f";
  void* mvec = dlopen("libmvec.so.1", RTLD_NOW);
  ASSERT_NE(mvec, nullptr);
  struct Unary {
    const char* name;
    float (*scalar)(float);
    float lo, hi;
    int64_t max_ulp;
  } unary[] = {{"_ZGVeN16v_expf", expf, -30.0f, 10.0f, 3},
               {"_ZGVeN16v_logf", logf, 1e-4f, 1e3f, 4},
               {"_ZGVeN16v_sinf", sinf, -20.0f, 20.0f, 2},
               {"_ZGVeN16v_cosf", cosf, -20.0f, 20.0f, 2}};
  Rng rng(9, 0);
  for (const Unary& u : unary) {
    void* fn = dlsym(mvec, u.name);
    ASSERT_NE(fn, nullptr) << u.name;
    int64_t worst = 0;
    for (int block = 0; block < 20000; ++block) {
      float x[16], y[16];
      for (float& v : x) v = rng.uniform(u.lo, u.hi);
      call16(fn, x, y);
      for (int l = 0; l < 16; ++l) worst = std::max(worst, ulp_distance(y[l], u.scalar(x[l])));
    }
    EXPECT_LE(worst, u.max_ulp) << u.name;
    EXPECT_GE(worst, 1) << u.name << ": libmvec now equals libm; tighten the bound";
  }
  void* pow16 = dlsym(mvec, "_ZGVeN16vv_powf");
  ASSERT_NE(pow16, nullptr);
  int64_t worst = 0;
  for (int block = 0; block < 20000; ++block) {
    float x[16], e[16], y[16];
    for (int l = 0; l < 16; ++l) x[l] = rng.uniform(0.01f, 4.0f), e[l] = rng.uniform(-3.0f, 3.0f);
    call16(pow16, x, e, y);
    for (int l = 0; l < 16; ++l) worst = std::max(worst, ulp_distance(y[l], powf(x[l], e[l])));
  }
  EXPECT_LE(worst, 1) << "_ZGVeN16vv_powf";
}

TEST(JitCompile, KernelsAreVectorisedWithAvx512) {
  if (!jit::host_has_avx512f())
    GTEST_SKIP() << "host has no avx512f: " << jit::host_target_description();
  const BuiltinKernel* basic = find_builtin_kernel("humanoid_basic_locomotion");
  ASSERT_NE(basic, nullptr);
  jit::KernelListing l = jit::inspect_reward(humanoid(), basic->source);
  ASSERT_TRUE(l.ok) << l.diagnostics;
  EXPECT_NE(l.optimized_ir.find("<16 x float>"), std::string::npos);
  EXPECT_NE(l.assembly.find("vsubps\t(%"), std::string::npos) << "no packed subtract";
  EXPECT_NE(l.assembly.find("zmm"), std::string::npos);
  // expf in a vectorised loop becomes libmvec's 16-lane AVX-512 variant.
  const BuiltinKernel* ant = find_builtin_kernel("ant_human");
  ASSERT_NE(ant, nullptr);
  jit::KernelListing la = jit::inspect_reward(find_env_spec("ant").schema, ant->source);
  ASSERT_TRUE(la.ok) << la.diagnostics;
  EXPECT_NE(la.optimized_ir.find("call <16 x float> @_ZGVeN16v_expf"), std::string::npos);
  EXPECT_NE(la.assembly.find("_ZGVeN16v_expf"), std::string::npos);
}

// scripts/test --sanitize raises the compile worker's wall-clock limit through the environment.
TEST(JitCompile, CompileTimeOutComesFromTheEnvironmentWhenSet) {
  const char* before = std::getenv("CURRICULLM_COMPILE_TIMEOUT_MS");
  const std::string saved = before ? before : "";
  unsetenv("CURRICULLM_COMPILE_TIMEOUT_MS");
  EXPECT_EQ(default_compile_timeout_ms(), 20000);
  EXPECT_EQ(CompileOptions{}.compile_timeout_ms, 20000);
  setenv("CURRICULLM_COMPILE_TIMEOUT_MS", "120000", 1);
  EXPECT_EQ(CompileOptions{}.compile_timeout_ms, 120000);
  for (const char* bad : {"abc", "999", "12.5", "3600001", "-5"}) {
    setenv("CURRICULLM_COMPILE_TIMEOUT_MS", bad, 1);
    try {
      default_compile_timeout_ms();
      ADD_FAILURE() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), std::string("CURRICULLM_COMPILE_TIMEOUT_MS=") + bad +
                                           ": not a whole number of milliseconds in [1000, "
                                           "3600000]");
    }
  }
  if (before)
    setenv("CURRICULLM_COMPILE_TIMEOUT_MS", saved.c_str(), 1);
  else
    unsetenv("CURRICULLM_COMPILE_TIMEOUT_MS");
}

TEST(JitCompile, KernelComputesTheSnippet) {
  const char* src =
      "constexpr float w = 0.5f;\n"
      "float reward_curriculum(const State& s) {\n"
      "  return w * s.command[0] - sum(s.torques) + (s.is_alive > 0.5f ? 1.0f : 0.0f);\n"
      "}\n";
  CompileResult r = compile_reward(humanoid(), src, no_cache());
  ASSERT_TRUE(r.ok) << r.diagnostics;
  ColumnStore cols = random_states(humanoid(), 37, 5);
  std::vector<float> out = run(r.kernel.fn(), cols);
  int cmd = humanoid().column_of("command"), tq = humanoid().column_of("torques");
  int alive = humanoid().column_of("is_alive");
  for (int i = 0; i < 37; ++i) {
    float t = 0;
    for (int k = 0; k < 12; ++k) t += cols.at(tq + k, i);
    float expect = 0.5f * cols.at(cmd, i) - t + (cols.at(alive, i) > 0.5f ? 1.0f : 0.0f);
    EXPECT_EQ(out[i], expect) << i;
  }
}

// A kernel compiled against a protocol's view (the humanoid's paper scales: only the tracked
// velocity components scaled) reads the env's columns and sees the view's normalisation.
TEST(JitCompile, KernelOfARescaledViewConvertsTheStoredColumnsOnLoad) {
  const EnvSpec& spec = find_env_spec("humanoid-velocity");
  const Schema view = rescaled_schema(spec.schema, spec.paper_scales);
  const char* src =
      "float reward_curriculum(const State& s) {\n"
      "  return s.base_lin_vel[2] + 100.0f * s.base_ang_vel[0] + 1000.0f * s.base_lin_vel[0];\n"
      "}\n";
  CompileResult r = compile_reward(view, src, no_cache());
  ASSERT_TRUE(r.ok) << r.diagnostics;
  CompileResult plain = compile_reward(spec.schema, src, no_cache());
  ASSERT_TRUE(plain.ok) << plain.diagnostics;
  ColumnStore cols = random_states(spec.schema, 70, 9);
  std::vector<float> out = run(r.kernel.fn(), cols), out_plain = run(plain.kernel.fn(), cols);
  const int lin = spec.schema.column_of("base_lin_vel"),
            ang = spec.schema.column_of("base_ang_vel");
  for (int i = 0; i < 70; ++i) {
    // Stored: v_z x1.5, w_x x0.3; shown: v_z x1, w_x x1; v_x x1.5 both.
    const float vz = cols.at(lin + 2, i) * (1.0f / 1.5f), wx = cols.at(ang, i) * (1.0f / 0.3f);
    // Near, not equal: this file's compiler may contract the sums into FMAs; a missed factor
    // (1.5 or 3.3) is far outside the tolerance.
    const double shown = vz + 100.0 * wx + 1000.0 * cols.at(lin, i);
    const double stored = cols.at(lin + 2, i) + 100.0 * cols.at(ang, i) + 1000.0 * cols.at(lin, i);
    EXPECT_NEAR(out[i], shown, 1e-5 * (1 + std::fabs(shown))) << i;
    EXPECT_NEAR(out_plain[i], stored, 1e-5 * (1 + std::fabs(stored))) << i;
  }
}

TEST(JitCompile, KernelWritesOnlyItsBlock) {
  CompileResult r = compile_reward(
      humanoid(), "float reward_curriculum(const State& s) { return 7.0f; }", no_cache());
  ASSERT_TRUE(r.ok) << r.diagnostics;
  ColumnStore cols = random_states(humanoid(), 100, 1);
  std::vector<float> out(100, -1.0f);
  r.kernel.fn()(cols.column_pointers(), 10, 77, out.data());
  for (int i = 0; i < 100; ++i) EXPECT_EQ(out[i], i >= 10 && i < 77 ? 7.0f : -1.0f) << i;
}

// The batch splits envs into blocks whose size depends on the thread count
// (curriculum's balanced_block_size), so a kernel's value for an env must not depend on where its
// block starts or ends: the vector body and the scalar remainder must agree, libmvec included.
TEST(JitCompile, RewardsDoNotDependOnTheBlockPartition) {
  const BuiltinKernel* ant = find_builtin_kernel("ant_human");
  ASSERT_NE(ant, nullptr);
  const Schema& schema = find_env_spec("ant").schema;
  CompileResult jit = compile_reward(schema, ant->source, no_cache());
  ASSERT_TRUE(jit.ok) << jit.diagnostics;
  ColumnStore cols = random_states(schema, 1013, 17);
  std::vector<float> whole = run(jit.kernel.fn(), cols);
  for (int block : {1, 7, 37, 48, 64, 100}) {
    std::vector<float> split(cols.num_rows(), -1.0f);
    for (int64_t b = 0; b < cols.num_rows(); b += block)
      jit.kernel.fn()(cols.column_pointers(), b, std::min<int64_t>(b + block, cols.num_rows()),
                      split.data());
    for (int64_t i = 0; i < cols.num_rows(); ++i)
      ASSERT_EQ(ulp_distance(split[i], whole[i]), 0) << "block " << block << ", env " << i;
  }
}

// A JIT kernel is a RewardKernelFn like the built-ins: in the fused block step of a batch it
// gives the rewards of its AOT twin (scalar math: bitwise), over several steps and auto-resets.
TEST(JitCompile, JitKernelPlugsIntoTheFusedBatchStep) {
  const BuiltinKernel* ant = find_builtin_kernel("ant_human");
  ASSERT_NE(ant, nullptr);
  jit::TestSwitches scalar_math;
  scalar_math.use_libmvec = false;
  CompileResult jit = jit::compile_reward_for_test(find_env_spec("ant").schema, ant->source,
                                                   no_cache(), scalar_math);
  ASSERT_TRUE(jit.ok) << jit.diagnostics;
  ThreadPool pool(2);
  constexpr int kEnvs = 40;
  BatchEnv with_jit(make_env("ant", kEnvs), pool, BatchConfig{7, 16});
  BatchEnv with_aot(make_env("ant", kEnvs), pool, BatchConfig{7, 16});
  with_jit.set_reward(jit.kernel.fn());
  with_aot.set_reward(ant->fn);
  with_jit.reset();
  with_aot.reset();
  Rng rng(3, 0);
  std::vector<float> actions(kEnvs * with_jit.action_dim());
  for (int step = 0; step < 20; ++step) {
    for (float& a : actions) a = rng.uniform(-1.0f, 1.0f);
    with_jit.step(actions);
    with_aot.step(actions);
    for (int i = 0; i < kEnvs; ++i)
      ASSERT_EQ(ulp_distance(with_jit.reward()[i], with_aot.reward()[i]), 0) << step << " " << i;
  }
}

TEST(JitDiagnostics, SyntaxErrorReportsTheUsersLineAndColumn) {
  const char* src =
      "float reward_curriculum(const State& s) {\n"
      "  float x = s.is_alive;\n"
      "  float y = x * 2.0f\n"
      "  return y;\n"
      "}\n";
  CompileResult r = compile_reward(humanoid(), src, no_cache());
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics, "reward.cpp:3:21: error: expected ';' at end of declaration\n");
}

TEST(JitDiagnostics, UnknownVariableIsNamedAtItsPosition) {
  const char* src =
      "float reward_curriculum(const State& s) {\n"
      "  return -fabsf(s.base_height);\n"
      "}\n";
  CompileResult r = compile_reward(humanoid(), src, no_cache());
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics, "reward.cpp:2:19: error: no member named 'base_height' in 'State'\n");
}

TEST(JitDiagnostics, WrongHelperUseShowsTheApiCandidate) {
  const char* src = "float reward_curriculum(const State& s) { return sum(s.is_alive); }\n";
  CompileResult r = compile_reward(humanoid(), src, no_cache());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.diagnostics.find("reward.cpp:1:50: error: no matching function for call to 'sum'"),
            std::string::npos)
      << r.diagnostics;
  EXPECT_NE(r.diagnostics.find("reward_api.h:"), std::string::npos) << r.diagnostics;
}

TEST(JitDiagnostics, MissingRewardFunctionIsOneClearLine) {
  CompileResult r =
      compile_reward(humanoid(), "float reward(const State& s) { return 1.0f; }\n", no_cache());
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics,
            "reward.cpp:1:1: error: the snippet must define 'float reward_curriculum(const State& "
            "s)'\n");
}

TEST(JitDiagnostics, UnclosedBraceIsBlamedOnTheSnippet) {
  const char* src = "float reward_curriculum(const State& s) {\n  return 1.0f;\n";
  CompileResult r = compile_reward(humanoid(), src, no_cache());
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.diagnostics,
            "reward.cpp:1:41: note: to match this '{'\n"
            "reward.cpp: error: the kernel loop generated around the snippet does not compile "
            "(expected unqualified-id): define 'float reward_curriculum(const State& s)' at file "
            "scope and close every brace, parenthesis and comment\n");
  EXPECT_EQ(r.diagnostics.find("<kernel loop>"), std::string::npos) << r.diagnostics;
  EXPECT_EQ(r.diagnostics.find("columns"), std::string::npos) << r.diagnostics;
}

class JitCache : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir();
    options_.cache_dir = dir_;
    clear_compile_memory_cache();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string dir_;
  CompileOptions options_;
};

TEST_F(JitCache, MemoryAndDiskHitsSkipCompilation) {
  const char* src = "float reward_curriculum(const State& s) { return 2.0f * s.is_alive; }\n";
  int64_t before = compile_worker_launches();
  CompileResult first = compile_reward(humanoid(), src, options_);
  ASSERT_TRUE(first.ok) << first.diagnostics;
  EXPECT_FALSE(first.cache_hit);
  EXPECT_EQ(compile_worker_launches(), before + 1);

  CompileResult memory = compile_reward(humanoid(), src, options_);
  ASSERT_TRUE(memory.ok);
  EXPECT_TRUE(memory.cache_hit);
  EXPECT_EQ(memory.kernel.fn(), first.kernel.fn());  // the very same code

  clear_compile_memory_cache();  // as a new process would start
  CompileResult disk = compile_reward(humanoid(), src, options_);
  ASSERT_TRUE(disk.ok) << disk.diagnostics;
  EXPECT_TRUE(disk.cache_hit);
  EXPECT_EQ(compile_worker_launches(), before + 1);
  ColumnStore cols = random_states(humanoid(), 50, 2);
  EXPECT_EQ(run(disk.kernel.fn(), cols), run(first.kernel.fn(), cols));

  int files = 0;
  for (auto& e : std::filesystem::directory_iterator(dir_ + "/jit")) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST_F(JitCache, FailuresAreCachedWithTheirDiagnostics) {
  const char* src = "float reward_curriculum(const State& s) { while (true) {} }\n";
  int64_t before = compile_worker_launches();
  CompileResult first = compile_reward(humanoid(), src, options_);
  EXPECT_FALSE(first.ok);
  clear_compile_memory_cache();
  CompileResult again = compile_reward(humanoid(), src, options_);
  EXPECT_FALSE(again.ok);
  EXPECT_TRUE(again.cache_hit);
  EXPECT_EQ(again.diagnostics, first.diagnostics);
  EXPECT_EQ(compile_worker_launches(), before + 1);
}

TEST_F(JitCache, KeyCoversSourceSchemaAndProbeSetting) {
  const char* src = "float reward_curriculum(const State& s) { return s.is_alive; }\n";
  int64_t before = compile_worker_launches();
  ASSERT_TRUE(compile_reward(humanoid(), src, options_).ok);
  ASSERT_TRUE(compile_reward(find_env_spec("ant").schema, src, options_).ok);
  ASSERT_TRUE(compile_reward(humanoid(), std::string(src) + "// changed\n", options_).ok);
  CompileOptions no_probe = options_;
  no_probe.probe = false;
  ASSERT_TRUE(compile_reward(humanoid(), src, no_probe).ok);
  EXPECT_EQ(compile_worker_launches(), before + 4);
}

TEST_F(JitCache, CorruptDiskEntryIsRecompiled) {
  const char* src = "float reward_curriculum(const State& s) { return 3.0f; }\n";
  ASSERT_TRUE(compile_reward(humanoid(), src, options_).ok);
  std::vector<std::filesystem::path> entries;
  for (auto& e : std::filesystem::directory_iterator(dir_ + "/jit")) entries.push_back(e.path());
  ASSERT_EQ(entries.size(), 1u);
  std::ofstream(entries[0], std::ios::trunc) << "garbage";
  clear_compile_memory_cache();
  int64_t before = compile_worker_launches();
  CompileResult r = compile_reward(humanoid(), src, options_);
  ASSERT_TRUE(r.ok) << r.diagnostics;
  EXPECT_FALSE(r.cache_hit);
  EXPECT_EQ(compile_worker_launches(), before + 1);
  // The recompile rewrote the entry: from memory-less start, the disk serves it again.
  EXPECT_NE(read_file(entries[0].string()), "garbage");
  clear_compile_memory_cache();
  CompileResult again = compile_reward(humanoid(), src, options_);
  EXPECT_TRUE(again.cache_hit);
  EXPECT_EQ(compile_worker_launches(), before + 1);
}

TEST_F(JitCache, KernelsOutliveTheCache) {
  CompileResult r = compile_reward(
      humanoid(), "float reward_curriculum(const State& s) { return 4.0f; }", options_);
  ASSERT_TRUE(r.ok);
  clear_compile_memory_cache();
  ColumnStore cols = random_states(humanoid(), 20, 3);
  EXPECT_EQ(run(r.kernel.fn(), cols), std::vector<float>(20, 4.0f));
}

TEST(JitCacheDir, ResolvesOptionThenEnvironmentThenHome) {
  CompileOptions o;
  o.cache_dir = "/tmp/explicit";
  EXPECT_EQ(resolve_cache_dir(o), "/tmp/explicit");
  o.cache_dir.clear();
  setenv("CURRICULLM_CACHE", "/tmp/from_env", 1);
  EXPECT_EQ(resolve_cache_dir(o), "/tmp/from_env");
  unsetenv("CURRICULLM_CACHE");
  std::string home = std::getenv("HOME") ? std::getenv("HOME") : "";
  setenv("HOME", "/home/someone", 1);
  EXPECT_EQ(resolve_cache_dir(o), "/home/someone/.cache/curricullm");
  setenv("HOME", home.c_str(), 1);
}

TEST(JitConcurrency, CandidatesCompileConcurrently) {
  std::string dir = temp_dir();
  clear_compile_memory_cache();
  constexpr int kThreads = 6;
  std::vector<CompileResult> results(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      CompileOptions o;
      o.cache_dir = dir;
      // Threads 0-2 compile distinct snippets, 3-5 all the same one (deduplicated).
      int value = t < 3 ? t : 3;
      std::string src = "float reward_curriculum(const State& s) { return " +
                        std::to_string(value) + ".0f + s.is_alive; }\n";
      results[t] = compile_reward(humanoid(), src, o);
    });
  for (auto& th : threads) th.join();
  ColumnStore cols = random_states(humanoid(), 40, 4);
  int alive = humanoid().column_of("is_alive");
  for (int t = 0; t < kThreads; ++t) {
    ASSERT_TRUE(results[t].ok) << results[t].diagnostics;
    std::vector<float> out = run(results[t].kernel.fn(), cols);
    float value = t < 3 ? t : 3;
    for (int i = 0; i < 40; ++i) EXPECT_EQ(out[i], value + cols.at(alive, i));
  }
  EXPECT_EQ(results[3].kernel.fn(), results[4].kernel.fn());
  EXPECT_EQ(results[4].kernel.fn(), results[5].kernel.fn());
  std::filesystem::remove_all(dir);
}

}  // namespace
