// `curricullm train` and `curricullm bench learner`: outputs, exit codes and error messages.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "learners/matmul_bf16.h"
#include "tests/support/cli_runner.h"

namespace {

using curricullm::testing::CommandResult;
using curricullm::testing::last_line;
using curricullm::testing::slurp;

CommandResult run(const std::string& args) {
  return curricullm::testing::run_curricullm(args);
}

std::string fresh_dir(const std::string& name) {
  std::string d = std::filesystem::temp_directory_path().string() + "/curricullm_train_" + name;
  std::filesystem::remove_all(d);
  return d;
}

// `train` of SAC on pendulum (seed 3) into `out`, with --json and `extra` flags.
CommandResult train_pendulum_sac(const std::string& out, int steps, const std::string& extra) {
  return run("train --env pendulum --human --algo sac --preset pendulum --steps " +
             std::to_string(steps) + " --seed 3" + extra + " --out " + out + " --json");
}

TEST(TrainCli, SacOnPendulumWritesCsvCheckpointsAndJson) {
  std::string out = fresh_dir("sac");
  CommandResult r = train_pendulum_sac(out, 2000, "");
  ASSERT_EQ(r.code, 0) << r.out;
  std::string csv = slurp(out + "/train.csv");
  EXPECT_EQ(csv.rfind("step,mean_return,episode_length,success_rate,episodes,critic_loss,"
                      "actor_loss,ent_coef,ent_coef_loss,steps_per_s,time_physics_s,"
                      "time_reward_s,time_env_other_s,time_inference_s,time_update_s,wall_time\n",
                      0),
            0u)
      << csv;
  EXPECT_NE(csv.find("\n1000,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\n2000,"), std::string::npos) << csv;
  EXPECT_TRUE(std::filesystem::exists(out + "/policy.ckpt"));
  EXPECT_EQ(std::filesystem::read_symlink(out + "/latest").string(), "policy.ckpt");
  std::string line = last_line(r.out);
  for (const char* k : {"\"env\": \"pendulum\"", "\"algo\": \"sac\"", "\"env_steps\": 2000",
                        "\"time_physics_s\"", "\"time_update_s\"", "\"checkpoint\""})
    EXPECT_NE(line.find(k), std::string::npos) << k << " in " << line;
  EXPECT_EQ(line.find("bf16_kernel"), std::string::npos) << line;  // float32: no kernel named
  // Fine-tuning from it.
  std::string tuned = fresh_dir("sac_tuned");
  CommandResult t =
      run("train --env pendulum --human --algo sac --preset pendulum --steps 1000 "
          "--init " +
          out + "/policy.ckpt --out " + tuned);
  EXPECT_EQ(t.code, 0) << t.out;
  // The earlier training is never replaced silently; --overwrite replaces it.
  const std::string policy = slurp(out + "/policy.ckpt");
  CommandResult again =
      run("train --env pendulum --human --algo sac --preset pendulum --steps 1000 --out " + out);
  EXPECT_EQ(again.code, 2);
  EXPECT_EQ(again.out,
            "curricullm: --out " + out +
                " already holds an earlier training (train.json, train.csv, policy.ckpt, "
                "latest); "
                "give --overwrite to replace it, or another directory\n");
  EXPECT_EQ(slurp(out + "/policy.ckpt"), policy);
  CommandResult over = run(
      "train --env pendulum --human --algo sac --preset pendulum --steps 1000 --overwrite --out " +
      out);
  EXPECT_EQ(over.code, 0) << over.out;
  EXPECT_NE(slurp(out + "/policy.ckpt"), policy);
  // A run directory is never trained into (its `latest` points at the chosen policy).
  std::string run_dir = fresh_dir("run_dir");
  std::filesystem::create_directories(run_dir);
  std::ofstream(run_dir + "/config.json") << "{}";
  CommandResult into_run =
      run("train --env pendulum --human --algo sac --steps 10 --overwrite --out " + run_dir);
  EXPECT_EQ(into_run.code, 2);
  EXPECT_EQ(into_run.out, "curricullm: --out " + run_dir +
                              " is a run directory (it has config.json); train into another "
                              "directory\n");
}

TEST(TrainCli, PpoOnPointReachWithAGoalFile) {
  std::string out = fresh_dir("ppo");
  std::filesystem::create_directories(out);
  std::ofstream(out + "/goal.txt")
      << "```goal\ngoal_x: [0.2, 0.4]  # near\ngoal_y: [-0.1, 0.1]\n```\n";
  CommandResult r =
      run("train --env point-reach --human --algo ppo --num-envs 16 --steps 1000 "
          "--goal " +
          out + "/goal.txt --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  std::string csv = slurp(out + "/train.csv");
  EXPECT_NE(csv.find("success_rate,episodes,final_distance,surrogate_loss"), std::string::npos);
  // 16 envs x 24 steps = 384 per iteration; 1000 rounds up to 3 iterations.
  EXPECT_NE(csv.find("\n1152,"), std::string::npos) << csv;
  EXPECT_NE(r.out.find("policy inference"), std::string::npos) << r.out;
  EXPECT_EQ(slurp(out + "/goals.txt"), "goal_x: [0.2, 0.4]\ngoal_y: [-0.1, 0.1]\n");
}

// --human trains what `run --method human` trains: on humanoid-velocity the official velocity
// task's +-1 m/s commands (EnvSpec::human_goals), not the +-2 target; goals.txt says so.
TEST(TrainCli, HumanOnTheHumanoidTrainsOnTheOfficialCommandRanges) {
  std::string out = fresh_dir("humanoid_human");
  CommandResult r =
      run("train --env humanoid-velocity --human --algo ppo --num-envs 4 --steps 96 --threads 1 "
          "--out " +
          out);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string goals = slurp(out + "/goals.txt");
  EXPECT_EQ(goals.substr(0, goals.find("heading")), "lin_vel_x: [-1, 1]\nlin_vel_y: [-1, 1]\n");
  EXPECT_EQ(goals.substr(goals.find("heading")).substr(0, 15), "heading: [-3.14");
  EXPECT_NE(r.out.find(out + "/goals.txt"), std::string::npos) << r.out;
  // A --goal file replaces them.
  std::ofstream(out + "/wide.txt") << "lin_vel_x: [-2, 2]\n";
  r =
      run("train --env humanoid-velocity --human --algo ppo --num-envs 4 --steps 96 --threads 1 "
          "--overwrite --goal " +
          out + "/wide.txt --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(slurp(out + "/goals.txt").substr(0, 38), "lin_vel_x: [-2, 2]\nlin_vel_y: [-2, 2]\n");
}

TEST(TrainCli, UsageAndInputErrors) {
  std::string out = fresh_dir("errors");
  CommandResult no_reward = run("train --env pendulum --steps 10 --out " + out);
  EXPECT_EQ(no_reward.code, 2);
  EXPECT_NE(no_reward.out.find("train: give exactly one of --reward FILE.cpp and --human"),
            std::string::npos)
      << no_reward.out;
  CommandResult both = run("train --env pendulum --human --reward x.cpp --steps 10 --out " + out);
  EXPECT_EQ(both.code, 2);
  EXPECT_NE(both.out.find("give exactly one of"), std::string::npos) << both.out;
  CommandResult her = run("train --env pendulum --human --algo sac --her --steps 10 --out " + out);
  EXPECT_EQ(her.code, 2);
  EXPECT_NE(her.out.find("--her needs a goal-conditioned env; 'pendulum' is not"),
            std::string::npos)
      << her.out;
  std::filesystem::create_directories(out);
  std::ofstream(out + "/bad_goal.txt") << "goal_x: [-3, 0.5]\n";
  CommandResult goal = run("train --env point-reach --human --steps 10 --goal " + out +
                           "/bad_goal.txt --out " + out);
  EXPECT_EQ(goal.code, 2);
  EXPECT_NE(goal.out.find(out + "/bad_goal.txt:1: goal 'goal_x': range [-3, 0.5] exceeds the "
                                "outer bounds [-1, 1]"),
            std::string::npos)
      << goal.out;
  std::ofstream(out + "/unknown_goal.txt") << "speed: [0, 1]\n";
  CommandResult unknown = run("train --env point-reach --human --steps 10 --goal " + out +
                              "/unknown_goal.txt --out " + out);
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.out.find("/unknown_goal.txt:1: unknown goal name 'speed' (allowed: goal_x, "
                             "goal_y)"),
            std::string::npos)
      << unknown.out;
  // A range must be whole: a cut-off line, a third number or junk after a number is refused,
  // and so is a file that names no goal at all (empty, or comments only).
  const std::pair<const char*, const char*> malformed[] = {
      {"goal_x: [-0.5, 0.5", ":1: expected '[lo, hi]' for goal_x, got '[-0.5, 0.5'"},
      {"# near\ngoal_x: [-0.5, 0.5, 0.7]\n",
       ":2: expected '[lo, hi]' for goal_x, got '[-0.5, 0.5, 0.7]'"},
      {"goal_x: [0.1, 0.2xyz]\n", ":1: expected '[lo, hi]' for goal_x, got '[0.1, 0.2xyz]'"},
      {"", ": no 'name: [lo, hi]' line (goal names: goal_x, goal_y)"},
      {"# nothing\n\n", ": no 'name: [lo, hi]' line (goal names: goal_x, goal_y)"},
  };
  for (const auto& [text, error] : malformed) {
    std::ofstream(out + "/malformed_goal.txt") << text;
    CommandResult r = run("train --env point-reach --human --steps 10 --goal " + out +
                          "/malformed_goal.txt --out " + out);
    EXPECT_EQ(r.code, 2) << text;
    EXPECT_EQ(r.out, "curricullm: " + out + "/malformed_goal.txt" + error + "\n") << text;
  }
  // The same rules as the LLM's goal block (core/goal_ranges.h): a name given twice, lo > hi.
  std::ofstream(out + "/twice_goal.txt") << "goal_x: [0, 0.5]\ngoal_x: [0, 0.2]\n";
  CommandResult twice = run("train --env point-reach --human --steps 10 --goal " + out +
                            "/twice_goal.txt --out " + out);
  EXPECT_EQ(twice.code, 2);
  EXPECT_NE(twice.out.find("/twice_goal.txt:2: goal 'goal_x' is given twice"), std::string::npos)
      << twice.out;
  std::ofstream(out + "/reversed_goal.txt") << "goal_y: [0.5, -0.5]\n";
  CommandResult reversed = run("train --env point-reach --human --steps 10 --goal " + out +
                               "/reversed_goal.txt --out " + out);
  EXPECT_EQ(reversed.code, 2);
  EXPECT_NE(
      reversed.out.find("/reversed_goal.txt:1: goal 'goal_y': lo 0.5 is greater than hi -0.5"),
      std::string::npos)
      << reversed.out;
  CommandResult missing =
      run("train --env pendulum --human --steps 10 --init /nonexistent.ckpt "
          "--out " +
          out);
  EXPECT_EQ(missing.code, 2);
  EXPECT_EQ(missing.out, "curricullm: --init /nonexistent.ckpt: no such file\n");
  std::ofstream(out + "/junk.ckpt") << "junk";
  CommandResult junk =
      run("train --env pendulum --human --steps 10 --init " + out + "/junk.ckpt --out " + out);
  EXPECT_EQ(junk.code, 2);  // an unreadable input, before any work
  EXPECT_EQ(junk.out, "curricullm: --init " + out + "/junk.ckpt: not a CurricuLLM checkpoint\n");
}

// --out holds one training: another directory's files are refused by name, and a training that
// cannot start (its learner not built) leaves --out as it was, an --overwrite's earlier training
// included.
TEST(TrainCli, OutIsRefusedWhenItHoldsOtherFilesAndKeptWhenTheTrainingCannotStart) {
  namespace fs = std::filesystem;
  const std::string base = "train --env point-reach --human --steps 200 --num-envs 4 --threads 1";
  const std::string own = fresh_dir("own_files");
  fs::create_directories(own);
  std::ofstream(own + "/reward.cpp") << "// mine\n";
  CommandResult mine = run(base + " --out " + own);
  EXPECT_EQ(mine.code, 2);
  EXPECT_EQ(mine.out, "curricullm: --out " + own +
                          " already holds an earlier training (reward.cpp); give --overwrite to "
                          "replace it, or another directory\n");
  EXPECT_EQ(slurp(own + "/reward.cpp"), "// mine\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(own), fs::directory_iterator()), 1);
  std::ofstream(own + "/experiment.json") << "{}\n";
  CommandResult experiment = run(base + " --overwrite --out " + own);
  EXPECT_EQ(experiment.code, 2);
  EXPECT_EQ(experiment.out, "curricullm: --out " + own +
                                " is an experiment directory (it has experiment.json); train "
                                "into another directory\n");
  CommandResult file = run(base + " --out " + own + "/reward.cpp");
  EXPECT_EQ(file.code, 2);
  EXPECT_EQ(file.out, "curricullm: --out " + own + "/reward.cpp: is a file, not a directory\n");
  const std::string none = fresh_dir("minibatches");
  CommandResult minibatches = run(base + " --ppo minibatches=1000 --out " + none);
  EXPECT_EQ(minibatches.code, 2);
  EXPECT_EQ(minibatches.out,
            "curricullm: train: a rollout of 4 envs x 24 steps has 96 samples, fewer than its "
            "1000 minibatches (--ppo minibatches, --num-envs)\n");
  EXPECT_FALSE(fs::exists(none));

  // An earlier training, then an --overwrite that cannot start: its SAC learner (sb3's [256,
  // 256]) cannot take the --init checkpoint's [128, 128] actor (robotics).
  const std::string earlier = fresh_dir("earlier");
  ASSERT_EQ(run(base + " --out " + earlier).code, 0);
  const std::string train_json = slurp(earlier + "/train.json");
  const std::string policy = slurp(earlier + "/policy.ckpt");
  const std::string sac = fresh_dir("robotics_sac");
  ASSERT_EQ(run(base + " --algo sac --preset robotics --out " + sac).code, 0);
  CommandResult shapes =
      run(base + " --algo sac --init " + sac + "/policy.ckpt --overwrite --out " + earlier);
  EXPECT_EQ(shapes.code, 1) << shapes.out;
  EXPECT_NE(shapes.out.find("does not match"), std::string::npos) << shapes.out;
  EXPECT_EQ(slurp(earlier + "/train.json"), train_json);
  EXPECT_EQ(slurp(earlier + "/policy.ckpt"), policy);
  // An --overwrite that trains replaces the earlier training whole.
  ASSERT_EQ(run(base + " --seed 5 --overwrite --out " + earlier).code, 0);
  EXPECT_NE(slurp(earlier + "/train.json"), train_json);
  EXPECT_NE(slurp(earlier + "/policy.ckpt"), policy);
}

// The field of a flat JSON line after "key": (up to the next comma or brace).
std::string json_field(const std::string& line, const std::string& key) {
  size_t at = line.find("\"" + key + "\": ");
  if (at == std::string::npos) return "<missing " + key + ">";
  at += key.size() + 4;
  return line.substr(at, line.find_first_of(",}", at) - at);
}

// The learning columns of train.csv's lines (all but steps_per_s, the time_*_s and wall_time).
std::vector<std::string> learning_rows(const std::string& csv) {
  std::vector<std::string> rows;
  std::istringstream in(csv);
  for (std::string line; std::getline(in, line);) {
    size_t cut = line.size();
    for (int i = 0; i < 7; ++i) cut = line.rfind(',', cut - 1);
    rows.push_back(line.substr(0, cut));
  }
  return rows;
}

// A killed training goes on from its newest periodic checkpoint with the flags of its
// train.json: the rows before it are the uninterrupted run's, the rows after the checkpoint that
// the killed process had written are dropped, and resuming twice (any thread count) gives the
// same learner.
TEST(TrainCli, ResumeContinuesFromTheNewestCheckpoint) {
  const std::string flags =
      "train --env ant --human --num-envs 16 --steps 3840 --seed 1 --threads 1";
  const std::string whole = fresh_dir("resume_whole"), d = fresh_dir("resume"),
                    copy = fresh_dir("resume_copy");
  ASSERT_EQ(run(flags + " --out " + whole).code, 0);
  // Report 6 of 10 writes its row, then dies before its checkpoint: ckpt_1920 (report 5) is the
  // newest.
  CommandResult killed = curricullm::testing::run_curricullm(flags + " --out " + d,
                                                             "CURRICULLM_TEST_KILL_AT_REPORT=6");
  ASSERT_EQ(killed.code, 128 + 9) << killed.out;
  EXPECT_NE(killed.out.find("test hook: kill -9 at report 6\n"), std::string::npos) << killed.out;
  EXPECT_EQ(std::filesystem::read_symlink(d + "/latest").string(), "ckpt_1920.ckpt");
  EXPECT_EQ(learning_rows(slurp(d + "/train.csv")).size(), 7u);  // header + 6 rows
  EXPECT_EQ(
      slurp(d + "/train.json"),
      "{\n    \"env\": \"ant\",\n    \"human\": true,\n    \"goal_file\": false,\n"
      "    \"algo\": \"ppo\",\n    \"preset\": \"sb3\",\n    \"ppo\": [],\n    \"sac\": [],\n"
      "    \"her\": false,\n    \"init\": \"\",\n    \"steps\": 3840,\n    \"num_envs\": 16,\n"
      "    \"seed\": 1,\n    \"shards\": 0\n}\n");
  std::filesystem::copy(
      d, copy,
      std::filesystem::copy_options::recursive | std::filesystem::copy_options::copy_symlinks);
  CommandResult resumed = run("train --resume " + d + " --threads 1 --json");
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  EXPECT_EQ(json_field(last_line(resumed.out), "env_steps"), "3840");
  EXPECT_EQ(json_field(last_line(resumed.out), "resumed_from"), "1920");
  EXPECT_NE(resumed.out.find("trained ppo on ant: 3840 env steps (resumed at 1920) in "),
            std::string::npos)
      << resumed.out;
  EXPECT_EQ(std::filesystem::read_symlink(d + "/latest").string(), "policy.ckpt");
  EXPECT_FALSE(std::filesystem::exists(d + "/ckpt_1920.ckpt"));
  ASSERT_EQ(run("train --resume " + copy + " --threads 2").code, 0);
  const std::vector<std::string> got = learning_rows(slurp(d + "/train.csv"));
  const std::vector<std::string> want = learning_rows(slurp(whole + "/train.csv"));
  ASSERT_EQ(got.size(), 11u);
  ASSERT_EQ(want.size(), 11u);
  EXPECT_EQ(std::vector<std::string>(got.begin(), got.begin() + 6),
            std::vector<std::string>(want.begin(), want.begin() + 6));
  for (int r = 6; r <= 10; ++r)
    EXPECT_EQ(got[r].substr(0, got[r].find(',')), std::to_string(384 * r));
  EXPECT_NE(got[6], want[6]);  // new episodes from step 1920 on
  EXPECT_EQ(got, learning_rows(slurp(copy + "/train.csv")));
  EXPECT_EQ(slurp(d + "/policy.ckpt"), slurp(copy + "/policy.ckpt"));

  // A finished training, flags beside --resume, and a directory without a checkpoint.
  CommandResult done = run("train --resume " + d);
  EXPECT_EQ(done.code, 2);
  EXPECT_EQ(done.out,
            "curricullm: --resume " + d + ": the training is finished (latest -> policy.ckpt)\n");
  CommandResult flag = run("train --resume " + copy + " --steps 100");
  EXPECT_EQ(flag.code, 2);
  EXPECT_EQ(flag.out, "curricullm: --resume takes the configuration from " + copy +
                          "/train.json; --steps cannot be given with it (only --threads and "
                          "--json)\n");
  const std::string early = fresh_dir("resume_early");
  ASSERT_EQ(curricullm::testing::run_curricullm(flags + " --out " + early,
                                                "CURRICULLM_TEST_KILL_AT_REPORT=1")
                .code,
            128 + 9);
  CommandResult none = run("train --resume " + early);
  EXPECT_EQ(none.code, 2);
  EXPECT_EQ(none.out, "curricullm: --resume " + early +
                          ": no checkpoint to resume from yet (the first is written after 10 % of "
                          "the steps); train it again with --overwrite\n");
  // Its train.json edited: each number is checked as its flag is, naming the file and the key
  // (a steps of 0 said "--steps is required").
  const std::string stored = slurp(early + "/train.json");
  for (const auto& [from, to, message] :
       {std::tuple<std::string, std::string, std::string>{
            "\"steps\": 3840", "\"steps\": 0", "\"steps\": 0 is out of range (1 to 1000000000000)"},
        {"\"num_envs\": 16", "\"num_envs\": -4", "\"num_envs\": -4 is out of range (1 to 1000000)"},
        {"\"shards\": 0", "\"shards\": 300", "\"shards\": 300 is out of range (1 to 256)"}}) {
    std::string edited = stored;
    ASSERT_NE(edited.find(from), std::string::npos) << from;
    edited.replace(edited.find(from), from.size(), to);
    std::ofstream(early + "/train.json", std::ios::trunc) << edited;
    CommandResult bad = run("train --resume " + early);
    EXPECT_EQ(bad.code, 2) << to;
    EXPECT_EQ(bad.out, "curricullm: " + early + "/train.json: " + message + "\n");
  }
  CommandResult missing = run("train --resume " + fresh_dir("resume_nothing"));
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.out.find("no train.json (not a training directory"), std::string::npos)
      << missing.out;
  EXPECT_EQ(run("train --human --steps 10 --out " + early).out,
            "curricullm: train: --env is required (or --resume DIR)\n");
}

// SAC resumes with its replay buffer (the checkpoint's) and its entropy coefficient; a --reward
// snippet comes from the directory's copy (the original file may be gone).
TEST(TrainCli, SacResumeKeepsTheRowsBeforeItsCheckpoint) {
  const std::string whole = fresh_dir("sac_resume_whole"), d = fresh_dir("sac_resume");
  ASSERT_EQ(train_pendulum_sac(whole, 3000, " --threads 1").code, 0);
  // The built-in reward's source: the JIT's kernel is the AOT one's bitwise twin.
  const std::string snippet = fresh_dir("sac_resume_reward.cpp");
  std::filesystem::copy_file(
      std::string(CURRICULLM_SOURCE_DIR) + "/kernels/builtin/pendulum_gym.cpp", snippet);
  CommandResult killed = curricullm::testing::run_curricullm(
      "train --env pendulum --reward " + snippet +
          " --algo sac --preset pendulum --steps 3000 --seed 3 --threads 1 --out " + d,
      "CURRICULLM_TEST_KILL_AT_REPORT=3");
  std::filesystem::remove(snippet);
  ASSERT_EQ(killed.code, 128 + 9) << killed.out;
  EXPECT_EQ(std::filesystem::read_symlink(d + "/latest").string(), "ckpt_2000.ckpt");
  CommandResult resumed = run("train --resume " + d + " --json");
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  EXPECT_EQ(json_field(last_line(resumed.out), "env_steps"), "3000");
  const std::vector<std::string> got = learning_rows(slurp(d + "/train.csv"));
  const std::vector<std::string> want = learning_rows(slurp(whole + "/train.csv"));
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(std::vector<std::string>(got.begin(), got.begin() + 3),
            std::vector<std::string>(want.begin(), want.begin() + 3));
  EXPECT_EQ(got[3].substr(0, 5), "3000,");
}

// --reward goes through the JIT; the built-in pendulum reward's source compiled there is the
// bitwise twin of the AOT kernel (no libmvec calls), so training is identical to --human.
TEST(TrainCli, RewardFileIsJitCompiledAndMatchesTheBuiltinTwin) {
  std::string source = std::string(CURRICULLM_SOURCE_DIR) + "/kernels/builtin/pendulum_gym.cpp";
  std::string out_jit = fresh_dir("jit_reward"), out_aot = fresh_dir("aot_reward");
  std::string common = " --env pendulum --algo sac --preset pendulum --steps 1500 --seed 3 --json";
  CommandResult jit = run("train --reward " + source + common + " --out " + out_jit);
  CommandResult aot = run("train --human" + common + " --out " + out_aot);
  ASSERT_EQ(jit.code, 0) << jit.out;
  ASSERT_EQ(aot.code, 0) << aot.out;
  for (const char* key : {"env_steps", "mean_return", "episode_length"})
    EXPECT_EQ(json_field(last_line(jit.out), key), json_field(last_line(aot.out), key)) << key;
  EXPECT_EQ(slurp(out_jit + "/reward.cpp"), slurp(source));
}

TEST(TrainCli, RewardFileErrorsNameTheFile) {
  std::string out = fresh_dir("bad_reward");
  std::filesystem::create_directories(out);
  std::ofstream(out + "/bad.cpp") << "float reward_curriculum(const State& s) {\n"
                                     "  return s.no_such_variable;\n}\n";
  CommandResult bad =
      run("train --env pendulum --reward " + out + "/bad.cpp --steps 10 --out " + out);
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find(out + "/bad.cpp:2:12: error: no member named 'no_such_variable'"),
            std::string::npos)
      << bad.out;
  CommandResult missing =
      run("train --env pendulum --reward /nonexistent/r.cpp --steps 10 --out " + out);
  EXPECT_EQ(missing.code, 2);
  EXPECT_EQ(missing.out, "curricullm: --reward /nonexistent/r.cpp: no such file\n");
}

TEST(BenchLearnerCli, JsonHasTheIssueKeys) {
  CommandResult ppo =
      run("bench learner --algo ppo --num-envs 64 --steps-per-env 8 --repeats 1 "
          "--json");
  ASSERT_EQ(ppo.code, 0) << ppo.out;
  std::string pl = last_line(ppo.out);
  for (const char* k : {"\"algo\": \"ppo\"", "\"samples_per_s\"", "\"gflops\"",
                        "\"gemm_peak_gflops\"", "\"ratio_vs_gemm\""})
    EXPECT_NE(pl.find(k), std::string::npos) << k << " in " << pl;
  CommandResult sac = run("bench learner --algo sac --gradient-steps 50 --solve-seeds 1 --json");
  ASSERT_EQ(sac.code, 0) << sac.out;
  std::string sl = last_line(sac.out);
  for (const char* k :
       {"\"algo\": \"sac\"", "\"samples_per_s\"", "\"gflops\"", "\"gemm_peak_gflops\"",
        "\"ratio_vs_gemm\"", "\"pendulum_solve_s\"", "\"pendulum_solve_steps\""})
    EXPECT_NE(sl.find(k), std::string::npos) << k << " in " << sl;
  EXPECT_EQ(run("bench learner --algo a2c").code, 2);
}

// A bf16 run names the kernel its bits come from (learners/matmul_bf16.h), or says why none runs.
TEST(TrainCli, Bf16RunsNameTheirKernel) {
  std::string out = fresh_dir("sac_bf16");
  CommandResult r = train_pendulum_sac(out, 300, " --sac bf16=1");
  if (!curricullm::bf16_available()) {
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.out.find("bf16 matrix products: " + curricullm::bf16_unavailable_reason()),
              std::string::npos)
        << r.out;
    return;
  }
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string line = last_line(r.out);
  EXPECT_NE(line.find(std::string("\"bf16_kernel\": \"") +
                      curricullm::bf16_kernel_name(curricullm::bf16_kernel()) + "\""),
            std::string::npos)
      << line;
}

}  // namespace
