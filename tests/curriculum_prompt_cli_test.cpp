// `curricullm prompt`: prints the three prompts for any env; usage errors exit 2.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <string>

#include "tests/support/cli_runner.h"

namespace {

using curricullm::testing::CommandResult;

CommandResult run(const std::string& args, bool with_stderr = true) {
  return curricullm::testing::run_curricullm(args, "", with_stderr);
}

TEST(PromptCli, PrintsEachStepForEachEnv) {
  for (const char* env : {"ant", "humanoid-velocity"})
    for (const char* step : {"curriculum", "taskcode", "evaluation"}) {
      CommandResult r = run(std::string("prompt --env ") + env + " --step " + step, false);
      EXPECT_EQ(r.code, 0) << env << " " << step << "\n" << r.out;
      EXPECT_EQ(r.out.rfind("### system\n", 0), 0u) << r.out.substr(0, 100);
      EXPECT_NE(r.out.find("\n### user\nEnvironment: " + std::string(env) + "\n"),
                std::string::npos);
      EXPECT_NE(r.out.find("base_lin_vel"), std::string::npos);
      EXPECT_EQ(r.out.find("{{"), std::string::npos);
    }
}

TEST(PromptCli, SubtaskSelectsTheExampleCurrentTaskAndHistory) {
  CommandResult first = run("prompt --env ant --step taskcode", false);
  EXPECT_EQ(first.out.find("Previous task"), std::string::npos);
  EXPECT_NE(first.out.find("Current task (task 1 of the curriculum):\nName: Stable standing"),
            std::string::npos);
  CommandResult third = run("prompt --env ant --step taskcode --subtask 3", false);
  EXPECT_NE(third.out.find("Previous task 2 (already learned):\nName: Tracking at 33%"),
            std::string::npos);
  EXPECT_NE(third.out.find("Current task (task 3 of the curriculum):\nName: Tracking at 67%"),
            std::string::npos);
  CommandResult eval = run("prompt --env ant --step evaluation --samples 2");
  EXPECT_NE(eval.out.find("Agent 2:\n"), std::string::npos);
  EXPECT_EQ(eval.out.find("Agent 3:"), std::string::npos);
  EXPECT_NE(eval.out.find("note: example current task = the builtin designer's task 1 of 4, "
                          "example statistics (zeros)"),
            std::string::npos);
}

TEST(PromptCli, JsonLastLineCarriesTheMessages) {
  CommandResult r = run("prompt --env ant --step curriculum --json", false);
  ASSERT_EQ(r.code, 0);
  size_t end = r.out.find_last_not_of('\n');
  std::string last = r.out.substr(r.out.rfind('\n', end) + 1);
  EXPECT_EQ(last.rfind("{\"env\": \"ant\", \"step\": \"curriculum\", \"subtask\": 1, \"system\": "
                       "\"You are a curriculum designer",
                       0),
            0u)
      << last.substr(0, 200);
}

TEST(PromptCli, UsageErrorsExitTwo) {
  CommandResult env = run("prompt --env nope --step curriculum");
  EXPECT_EQ(env.code, 2);
  EXPECT_NE(env.out.find("unknown env 'nope' (known: ant"), std::string::npos) << env.out;
  EXPECT_EQ(run("prompt --env ant --step poem").code, 2);
  CommandResult sub = run("prompt --env ant --step taskcode --subtask 9");
  EXPECT_EQ(sub.code, 2);
  EXPECT_NE(sub.out.find("--subtask 9 is out of range: the example curriculum of ant has 4 tasks"),
            std::string::npos)
      << sub.out;
}

}  // namespace
