// `curricullm kernel check|bench` and `curricullm bench kernel`: exit codes, messages with the
// user's file name and line:column, and the --json contract.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "tests/support/cli_runner.h"

namespace {

using curricullm::testing::CommandResult;
using curricullm::testing::last_line;

class KernelCli : public ::testing::Test {
 protected:
  void SetUp() override {
    char path[] = "/tmp/curricullm_jit_cli_XXXXXX";
    ASSERT_NE(mkdtemp(path), nullptr);
    dir_ = path;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& text) {
    std::string path = dir_ + "/" + name;
    std::ofstream(path) << text;
    return path;
  }
  CommandResult run(const std::string& args) {
    return curricullm::testing::run_curricullm(args, "CURRICULLM_CACHE=" + dir_ + "/cache");
  }
  std::string dir_;
};

TEST_F(KernelCli, CheckPrintsOkForAGoodSnippet) {
  std::string file = write("good.cpp",
                           "float reward_curriculum(const State& s) {\n"
                           "  return -fabsf(s.command[0] - s.base_lin_vel[0]) + s.is_alive;\n"
                           "}\n");
  CommandResult r = run("kernel check --env humanoid-velocity " + file);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out, "ok\n");
}

TEST_F(KernelCli, CheckReportsDiagnosticsAtTheUsersFileLineAndColumn) {
  std::string file = write("bad.cpp",
                           "float reward_curriculum(const State& s) {\n"
                           "  float r = 0;\n"
                           "  while (r < 1) r += 0.1f;\n"
                           "  return r;\n"
                           "}\n");
  const std::string want = file +
                           ":3:3: error: while loops are not allowed; use 'for (int i = <literal>; "
                           "i < <literal <= 64>; ++i)'\n";
  CommandResult r = run("kernel check --env humanoid-velocity " + file);
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out, want);
  // kernel bench reads the same (it said "curricullm: error: reward.cpp:3:3: ...").
  CommandResult bench = run("kernel bench --env humanoid-velocity --min-seconds 0.01 " + file);
  EXPECT_EQ(bench.code, 1);
  EXPECT_EQ(bench.out, want);
}

TEST_F(KernelCli, CheckUsageErrorsExitTwo) {
  std::string file = write("good.cpp", "float reward_curriculum(const State& s) { return 1; }\n");
  CommandResult env = run("kernel check --env nope " + file);
  EXPECT_EQ(env.code, 2);
  EXPECT_NE(env.out.find("unknown env 'nope' (known: ant, humanoid-velocity"), std::string::npos)
      << env.out;
  CommandResult missing = run("kernel check --env ant " + dir_ + "/missing.cpp");
  EXPECT_EQ(missing.code, 2);
  EXPECT_EQ(missing.out, "curricullm: reward file " + dir_ + "/missing.cpp: no such file\n");
  CommandResult no_file = run("kernel check --env ant");
  EXPECT_EQ(no_file.code, 2);
  // Checked before reading: /dev/zero would grow memory without bound, a FIFO block forever.
  CommandResult zero = run("kernel check --env ant /dev/zero");
  EXPECT_EQ(zero.code, 2);
  EXPECT_EQ(zero.out, "curricullm: reward file /dev/zero: not a regular file\n");
  CommandResult dir = run("kernel check --env ant " + dir_);
  EXPECT_EQ(dir.code, 2);
  EXPECT_EQ(dir.out, "curricullm: reward file " + dir_ + ": is a directory, not a file\n");
}

TEST_F(KernelCli, BenchJsonHasEveryKey) {
  std::string file = write("basic.cpp",
                           "float reward_curriculum(const State& s) {\n"
                           "  return -0.05f * sum_abs(s.torques) + s.is_alive;\n"
                           "}\n");
  CommandResult r = run("kernel bench --env humanoid-velocity " + file +
                        " --num-envs 512 --min-seconds 0.02 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  std::string line = last_line(r.out);
  for (const char* k :
       {"{\"env\": \"humanoid-velocity\"", "\"num_envs\": 512", "\"jit_envs_per_s\"",
        "\"aot_envs_per_s\"", "\"ratio_jit_vs_aot\"", "\"compile_ms_cold\"", "\"compile_ms_warm\"",
        "\"max_abs_diff_jit_vs_aot\": 0,"})
    EXPECT_NE(line.find(k), std::string::npos) << k << " in " << line;
}

TEST_F(KernelCli, BenchOfABadSnippetFailsWithItsDiagnostics) {
  std::string file =
      write("bad.cpp", "float reward_curriculum(const State& s) { return s.nope; }\n");
  CommandResult r = run("kernel bench --env humanoid-velocity " + file + " --num-envs 64");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("no member named 'nope' in 'State'"), std::string::npos) << r.out;
}

TEST_F(KernelCli, BenchKernelComparesJitAotAndPyTorch) {
  CommandResult r = run("bench kernel --num-envs 256,1024 --min-seconds 0.02 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  std::string line = last_line(r.out);
  for (const char* k :
       {"\"reward\": \"humanoid_basic_locomotion\"", "{\"num_envs\": 256", "{\"num_envs\": 1024",
        "\"ratio_jit_vs_aot\"", "\"torch_envs_per_s\"", "\"ratio_jit_vs_torch\"",
        "\"torch_soa_envs_per_s\"", "\"compile_ms_warm\"", "\"torch_threads\": 1"})
    EXPECT_NE(line.find(k), std::string::npos) << k << " in " << line;
  EXPECT_EQ(line.find("torch_error"), std::string::npos) << line;
  // The three implementations compute the same reward.
  EXPECT_NE(line.find("\"max_abs_diff_jit_vs_aot\": 0,"), std::string::npos) << line;
  size_t d = line.find("\"max_abs_diff_jit_vs_torch\": ");
  ASSERT_NE(d, std::string::npos);
  EXPECT_LT(std::stod(line.substr(d + 29)), 1e-5) << line;
}

}  // namespace
