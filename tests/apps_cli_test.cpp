// The `curricullm` binary: exit codes, messages and the --json contract of its verbs.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <string>

#include "tests/support/cli_runner.h"

namespace {

using curricullm::testing::CommandResult;
using curricullm::testing::last_line;

CommandResult run(const std::string& args) {
  return curricullm::testing::run_curricullm(args);
}

TEST(Cli, EnvsListsTheAntSchema) {
  CommandResult r = run("envs");
  EXPECT_EQ(r.code, 0);
  for (const char* v : {"command", "base_lin_vel", "base_ang_vel", "projected_gravity",
                        "base_height", "joint_pos", "joint_vel", "torques", "is_alive"})
    EXPECT_NE(r.out.find(v), std::string::npos) << v;
  EXPECT_NE(
      r.out.find("\n  torques            8  N m             x0.00666667 applied joint torques"),
      std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("\n  goal space: lin_vel_x target [-1, 1], outer bounds [-1, 1] m/s\n"),
            std::string::npos);
  EXPECT_NE(
      r.out.find("\n  goal space: goal_dist_threshold target [15, 15], outer bounds [3, 15] m\n"),
      std::string::npos);
  CommandResult j = run("envs --json");
  EXPECT_EQ(j.code, 0);
  std::string line = last_line(j.out);
  EXPECT_EQ(line.rfind("{\"envs\": [{\"name\": \"ant\"", 0), 0u) << line;
  EXPECT_NE(line.find("{\"name\": \"torques\", \"width\": 8, \"unit\": \"N m\""),
            std::string::npos);
}

TEST(Cli, BenchEnvJsonHasEveryKey) {
  CommandResult r = run("bench env --env ant --num-envs 8 --steps 5 --threads 2 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  std::string line = last_line(r.out);
  for (const char* k :
       {"\"env\": \"ant\"", "\"num_envs\": 8", "\"threads\": 2", "\"env_steps_per_s\"",
        "\"physics_steps_per_s\"", "\"raw_physics_steps_per_s\"", "\"overhead\"", "\"scaling\"",
        "\"bytes_per_env\""})
    EXPECT_NE(line.find(k), std::string::npos) << k << " in " << line;
}

TEST(Cli, UsageErrorsExitTwoWithAMessage) {
  CommandResult unknown = run("bench env --env nope --num-envs 4 --steps 2");
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.out.find("unknown env 'nope' (known: ant"), std::string::npos) << unknown.out;
  CommandResult zero = run("bench env --env ant --num-envs 0 --steps 2");
  EXPECT_EQ(zero.code, 2);
  EXPECT_NE(zero.out.find("--num-envs"), std::string::npos) << zero.out;
  CommandResult bad_flag = run("envs --bogus");
  EXPECT_EQ(bad_flag.code, 2);
  EXPECT_NE(bad_flag.out.find("--bogus"), std::string::npos) << bad_flag.out;
}

// Numeric flags are read strictly in every verb: a whole number or a finite real, within its
// range, or a usage error naming the flag, the value and the range in plain numbers.
TEST(Cli, NumericFlagsAreStrict) {
  const std::pair<const char*, const char*> cases[] = {
      {"train --env pendulum --human --out /tmp/curricullm_flags --steps abc",
       "--steps: 'abc' is not a whole number"},
      {"train --env pendulum --human --out /tmp/curricullm_flags --steps 9223372036854775808",
       "--steps: 9223372036854775808 is out of range (1 to 1000000000000)"},
      {"train --env pendulum --human --out /tmp/curricullm_flags --steps 1e3",
       "--steps: '1e3' is not a whole number"},
      {"train --env pendulum --human --out /tmp/curricullm_flags --steps 10 --seed -1",
       "--seed: '-1' is not a whole number >= 0"},
      {"run --env ant --seed 18446744073709551616",
       "--seed: 18446744073709551616 is out of range (0 to 18446744073709551615)"},
      {"run --env ant --num-envs 2000000000",
       "--num-envs: 2000000000 is out of range (1 to 1000000)"},
      {"run --env ant --temperature nan", "--temperature: nan is not a finite number"},
      {"run --env ant --temperature 3", "--temperature: 3 is out of range (0 to 2)"},
      {"run --env ant --temperature x", "--temperature: 'x' is not a number"},
      {"eval --env ant --policy x.ckpt --episodes -3",
       "--episodes: -3 is out of range (1 to 1000000000000)"},
      {"experiment --env ant --out /tmp/curricullm_flags_e --seeds 0",
       "--seeds: 0 is out of range (1 to 1000000000000)"},
  };
  for (const auto& [args, message] : cases) {
    SCOPED_TRACE(args);
    CommandResult r = run(args);
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.out.rfind(message, 0), 0u) << r.out;
  }
}

}  // namespace
