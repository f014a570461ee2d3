// The `curricullm` binary: exit codes, messages and the --json contract of its verbs.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "apps/commands.h"
#include "tests/support/cli_runner.h"

namespace {

using curricullm::testing::CommandResult;
using curricullm::testing::last_line;

CommandResult run(const std::string& args) {
  return curricullm::testing::run_curricullm(args);
}

// Exit codes follow what failed: usage_checked turns the checks' invalid_argument into a usage
// error (exit 2) and lets every other exception through (main exits 1 on those).
TEST(Cli, OnlyTheChecksOfFlagsAndInputsAreUsageErrors) {
  using curricullm::usage_checked;
  using curricullm::UsageError;
  try {
    usage_checked([] { throw std::invalid_argument("--steps must be >= 1"); });
    ADD_FAILURE() << "no exception";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "--steps must be >= 1");
  }
  EXPECT_THROW(usage_checked([] { throw UsageError("bad flag"); }), UsageError);
  EXPECT_THROW(usage_checked([] { throw std::runtime_error("work"); }), std::runtime_error);
  EXPECT_EQ(usage_checked([] { return 7; }), 7);
  // Whole commands: a bad env name is a usage error in every verb that takes one.
  for (const char* args : {"bench env --env nope --num-envs 4 --steps 2", "bench loop --env nope",
                           "eval --env nope --policy x.ckpt", "kernel check --env nope x.cpp",
                           "train --env nope --human --steps 10 --out /tmp/x", "run --env nope",
                           "experiment --env nope --out /tmp/curricullm_nope",
                           "prompt --env nope --step curriculum"}) {
    CommandResult r = run(args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.out;
    EXPECT_NE(r.out.find("unknown env 'nope' (known: ant"), std::string::npos)
        << args << ": " << r.out;
  }
}

TEST(Cli, EnvsListsTheAntSchema) {
  CommandResult r = run("envs");
  EXPECT_EQ(r.code, 0);
  for (const char* v :
       {"command", "base_lin_vel", "base_ang_vel", "projected_gravity", "base_height", "joint_pos",
        "joint_vel", "torques", "is_alive", "joint_past_limits"})
    EXPECT_NE(r.out.find(v), std::string::npos) << v;
  EXPECT_NE(
      r.out.find("\n  torques            8  N m             x0.00666667 applied joint torques"),
      std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("ant  (obs 29, actions 8 in [-1, 1], 1000 steps of 0.050 s)\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("humanoid-velocity  (obs 45, actions 12 in [-100, 100], 1000 steps of "
                       "0.020 s)\n"),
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
  EXPECT_NE(
      line.find("\"name\": \"ant\", \"obs_dim\": 29, \"action_dim\": 8, \"action_bound\": 1,"),
      std::string::npos);
  EXPECT_NE(line.find("\"name\": \"humanoid-velocity\", \"obs_dim\": 45, \"action_dim\": 12, "
                      "\"action_bound\": 100,"),
            std::string::npos);
  EXPECT_NE(line.find("{\"name\": \"torques\", \"width\": 8, \"unit\": \"N m\""),
            std::string::npos);
  // --protocol paper's scales beside each env's own (EnvSpec::paper_scales).
  EXPECT_NE(line.find("{\"name\": \"base_lin_vel\", \"width\": 3, \"unit\": \"m/s\", \"scale\": "
                      "[1.5], \"paper_scale\": [1.5, 1.5, 1], "),
            std::string::npos);
  EXPECT_NE(line.find("\"name\": \"base_ang_vel\", \"width\": 3, \"unit\": \"rad/s\", \"scale\": "
                      "[0.30000001192092896], \"paper_scale\": [1, 1, 0.30000001192092896], "),
            std::string::npos);
  EXPECT_NE(line.find("\"name\": \"torso_velocity\", \"width\": 2, \"unit\": \"m/s\", "
                      "\"scale\": [1], \"paper_scale\": [2], "),
            std::string::npos);
  EXPECT_NE(line.find("\"name\": \"end_effector_linear_velocity\", \"width\": 3, \"unit\": "
                      "\"m/s\", \"scale\": [1], \"paper_scale\": [0.04000000283122063], "),
            std::string::npos);
  EXPECT_NE(line.find("{\"name\": \"torques\", \"width\": 8, \"unit\": \"N m\", \"scale\": "
                      "[0.006666666828095913], \"paper_scale\": [0.006666666828095913], "),
            std::string::npos);
}

TEST(Cli, BenchEnvJsonHasEveryKey) {
  CommandResult r = run("bench env --env ant --num-envs 8 --steps 5 --threads 2 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  std::string line = last_line(r.out);
  for (const char* k :
       {"\"env\": \"ant\"", "\"num_envs\": 8", "\"threads\": 2", "\"env_steps_per_s\"",
        "\"physics_steps_per_s\"", "\"raw_physics_steps_per_s\"", "\"overhead\"", "\"scaling\"",
        "\"bytes_per_env\"", "\"threads\": 2, \"actions\": \"uniform\""})
    EXPECT_NE(line.find(k), std::string::npos) << k << " in " << line;
  CommandResult gaussian =
      run("bench env --env ant --num-envs 8 --steps 5 --actions gaussian --json");
  ASSERT_EQ(gaussian.code, 0) << gaussian.out;
  EXPECT_NE(last_line(gaussian.out).find("\"actions\": \"gaussian\""), std::string::npos);
  // "policy" comes with a checkpoint only (--policy), never as a random source.
  CommandResult bad = run("bench env --env ant --num-envs 8 --steps 5 --actions policy");
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(bad.out.rfind("--actions: policy not in {uniform,gaussian}", 0), 0u) << bad.out;
  const std::string dir = std::filesystem::temp_directory_path().string() + "/curricullm_bench_pi";
  std::filesystem::remove_all(dir);
  ASSERT_EQ(run("train --env ant --human --num-envs 4 --steps 96 --out " + dir).code, 0);
  const std::string with_policy =
      "bench env --env ant --num-envs 8 --steps 5 --policy " + dir + "/policy.ckpt";
  CommandResult stepped = run(with_policy + " --json");
  ASSERT_EQ(stepped.code, 0) << stepped.out;
  EXPECT_NE(last_line(stepped.out).find("\"actions\": \"policy\""), std::string::npos);
  CommandResult both = run(with_policy + " --actions gaussian");
  EXPECT_EQ(both.code, 2);
  EXPECT_EQ(both.out.rfind("--actions excludes --policy", 0), 0u) << both.out;
  CommandResult other_env =
      run("bench env --env fetch-push --num-envs 8 --steps 5 --policy " + dir + "/policy.ckpt");
  EXPECT_EQ(other_env.code, 2);
  EXPECT_EQ(other_env.out, "curricullm: --policy " + dir +
                               "/policy.ckpt: was trained on 'ant', not 'fetch-push'\n");
}

TEST(Cli, UsageErrorsExitTwoWithAMessage) {
  CommandResult unknown = run("bench env --env nope --num-envs 4 --steps 2");
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.out.find("unknown env 'nope' (known: ant"), std::string::npos) << unknown.out;
  CommandResult zero = run("bench env --env ant --num-envs 0 --steps 2");
  EXPECT_EQ(zero.code, 2);
  EXPECT_EQ(
      zero.out,
      "--num-envs: 0 is out of range (1 to 1000000)\nRun with --help for more information.\n");
  CommandResult no_peer =
      run("bench env --env humanoid-velocity --num-envs 4 --steps 2 --vs mujoco");
  EXPECT_EQ(no_peer.code, 2);
  EXPECT_EQ(no_peer.out,
            "curricullm: --vs mujoco is available for --env ant, antmaze-umaze and fetch-push only "
            "(got 'humanoid-velocity')\n");
  CommandResult empty_out = run("run --env point-reach --out \"\"");  // an unset variable
  EXPECT_EQ(empty_out.code, 2);
  EXPECT_EQ(empty_out.out, "--out: empty path\nRun with --help for more information.\n");
  CommandResult bad_flag = run("envs --bogus");
  EXPECT_EQ(bad_flag.code, 2);
  EXPECT_EQ(
      bad_flag.out,
      "The following argument was not expected: --bogus\nRun with --help for more information.\n");
  // A learner's name=value settings: the flag, the setting and what is wrong with it.
  const std::string train = "train --env pendulum --human --out /tmp/curricullm_flags --steps 10";
  const std::pair<const char*, const char*> refused[] = {
      {" --sac bf16=1", "curricullm: train: --sac applies to --algo sac only\n"},
      {" --preset robotics", "curricullm: train: --preset applies to --algo sac only\n"},
      {" --algo sac --sac tau=x", "curricullm: --sac 'tau=x': 'x' is not a number\n"},
      {" --algo sac --sac tau=2", "curricullm: SAC: tau must be in (0, 1], got 2\n"},
      {" --ppo gamma=2", "curricullm: PPO: gamma must be in [0, 1], got 2\n"},
  };
  for (const auto& [flags, text] : refused) {
    CommandResult r = run(train + flags);
    EXPECT_EQ(r.code, 2) << flags;
    EXPECT_EQ(r.out, text) << flags;
  }
  EXPECT_FALSE(std::filesystem::exists("/tmp/curricullm_flags/train.csv"));
}

// Numeric flags are read strictly in every verb: a whole number or a finite real, within its
// range, or a usage error naming the flag, the value and the range in plain numbers.
// The same problem with a file the user named reads the same in every verb: exit 2 before any
// work, "<flag> <path>: <reason>", nothing written.
TEST(Cli, AnInputFileProblemReadsTheSameInEveryVerb) {
  namespace fs = std::filesystem;
  const std::string dir = fs::temp_directory_path().string() + "/curricullm_cli_inputs";
  fs::remove_all(dir);
  fs::create_directories(dir + "/a_directory");
  { std::ofstream(dir + "/junk.ckpt") << "junk"; }
  const std::string out = dir + "/out";
  struct Verb {
    std::string flag;     // as the message names it
    std::string command;  // with {} for the path
  };
  const std::vector<Verb> verbs = {
      {"--policy", "eval --env ant --policy {}"},
      {"--policy", "bench env --env ant --num-envs 4 --steps 2 --policy {}"},
      {"--reward", "train --env ant --reward {} --steps 10 --out " + out},
      {"--init", "train --env ant --human --init {} --steps 10 --out " + out},
      {"--goal", "train --env ant --human --goal {} --steps 10 --out " + out},
      {"reward file", "kernel check --env ant {}"},
      {"reward file", "kernel bench --env ant {}"},
      {"--llm replay:", "run --env ant --llm replay:{} --out " + out},
  };
  for (const auto& [path, reason] : std::vector<std::pair<std::string, std::string>>{
           {dir + "/a_directory", "is a directory, not a file"},
           {dir + "/missing", "no such file"},
           {"/dev/zero", "not a regular file"}}) {
    for (const Verb& v : verbs) {
      std::string command = v.command;
      command.replace(command.find("{}"), 2, path);
      SCOPED_TRACE(command);
      CommandResult r = run(command);
      EXPECT_EQ(r.code, 2);
      const char* gap = v.flag.back() == ':' ? "" : " ";
      EXPECT_EQ(r.out, "curricullm: " + v.flag + gap + path + ": " + reason + "\n");
      EXPECT_FALSE(fs::exists(out));
    }
  }
  // A corrupt checkpoint and one of another env: the same in eval and train --init.
  const std::string junk = dir + "/junk.ckpt";
  for (const std::string& flag : {std::string("--policy"), std::string("--init")}) {
    CommandResult r = run(flag == "--policy" ? "eval --env ant --policy " + junk
                                             : "train --env ant --human --init " + junk +
                                                   " --steps 10 --out " + out);
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.out, "curricullm: " + flag + " " + junk + ": not a CurricuLLM checkpoint\n");
    EXPECT_FALSE(fs::exists(out));
  }
}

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
       "--episodes: -3 is out of range (1 to 2147483647)"},
      {"experiment --env ant --out /tmp/curricullm_flags_e --seeds 0",
       "--seeds: 0 is out of range (1 to 1000)"},
      // An int flag's range is its type's (CLI11 said "Could not convert" beyond it); an int64
      // one keeps 1e12.
      {"run --env ant --eval-episodes 3000000000",
       "--eval-episodes: 3000000000 is out of range (1 to 2147483647)"},
      {"run --env ant --final-steps 3000000000000",
       "--final-steps: 3000000000000 is out of range (1 to 1000000000000)"},
      {"experiment --env ant --out /tmp/curricullm_flags_e --methods ''",
       "--methods: empty list (leave --methods out for every method that applies)"},
      {"experiment --env ant --out /tmp/curricullm_flags_e --methods sac,,her",
       "--methods: an empty method name in 'sac,,her'"},
      {"experiment --env ant --out /tmp/curricullm_flags_e --methods human,",
       "--methods: an empty method name in 'human,'"},
      {"experiment --env ant --out /tmp/curricullm_flags_e --methods human,zeroshot,human",
       "--methods: 'human' is listed twice in 'human,zeroshot,human'"},
  };
  for (const auto& [args, message] : cases) {
    SCOPED_TRACE(args);
    CommandResult r = run(args);
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.out.rfind(message, 0), 0u) << r.out;
  }
}

}  // namespace
