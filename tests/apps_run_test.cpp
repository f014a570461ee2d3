// `curricullm run`, `eval` and `report` as child processes: the run directory, kill -9 at several
// points + --resume reproducing the uninterrupted metrics.json byte for byte, replaying a run's
// transcript, the hand-written ant transcript, usage errors, evaluating a saved policy, the
// report. Tiny budgets on ant (2 candidates x 16 envs, two PPO rollouts per subtask).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "curriculum/run_dir.h"
#include "tests/support/cli_runner.h"

namespace {

namespace fs = std::filesystem;

const std::string kBinary = std::string(CURRICULLM_BINARY_DIR) + "/apps/curricullm";
const std::string kTiny =
    "--env ant --samples 2 --num-envs 16 --steps-per-subtask 768 --final-steps 768 "
    "--eval-episodes 2 --eval-horizon 50 --final-episodes 4 --seed 1";

using curricullm::testing::CommandResult;
using curricullm::testing::last_line;
using curricullm::testing::slurp;

CommandResult run(const std::string& args, const std::string& env = "") {
  return curricullm::testing::run_curricullm(args, env);
}

std::string fresh_dir(const std::string& name) {
  std::string d = fs::temp_directory_path().string() + "/curricullm_apps_run_" + name;
  fs::remove_all(d);
  return d;
}

// Child processes share one JIT cache of their own.
class Environment : public ::testing::Environment {
 public:
  void SetUp() override {
    std::string cache = fs::temp_directory_path().string() + "/curricullm_apps_run_jit_cache";
    setenv("CURRICULLM_CACHE", cache.c_str(), 1);
  }
};
const auto* const kEnvironment = ::testing::AddGlobalTestEnvironment(new Environment);

// The uninterrupted run every kill/resume and replay test compares with (one per process:
// ctest runs each test in a process of its own, possibly two at once).
const std::string& baseline() {
  static const std::string dir = [] {
    std::string d = fresh_dir("baseline_" + std::to_string(getpid()));
    CommandResult r = run("run " + kTiny + " --out " + d + " --json");
    EXPECT_EQ(r.code, 0) << r.out;
    return d;
  }();
  return dir;
}

void expect_same_metrics_as_baseline(const std::string& dir) {
  EXPECT_EQ(slurp(dir + "/metrics.json"), slurp(baseline() + "/metrics.json"));
  for (int n = 1; n <= 4; ++n)
    EXPECT_EQ(slurp(dir + "/subtask_" + std::to_string(n) + "/decision.json"),
              slurp(baseline() + "/subtask_" + std::to_string(n) + "/decision.json"))
        << "subtask " << n;
}

TEST(RunCli, WritesTheRunDirectoryLogsAndAJsonLine) {
  std::string d = fresh_dir("cli");
  CommandResult r = run("run " + kTiny + " --out " + d + " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("run directory: " + d + "\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[run] subtask 1/4: Stable standing"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[run]   subtask 4/4 training 2 candidate(s): 768/768 steps each"),
            std::string::npos)
      << r.out;  // not a TTY: progress as log lines
  EXPECT_NE(r.out.find("final metrics (target task, 4 episodes):"), std::string::npos);
  std::string line = last_line(r.out);
  for (const char* k :
       {"\"run_dir\": \"", "\"env\": \"ant\"", "\"method\": \"curricullm\"",
        "\"llm\": \"builtin designer (no LLM)\"", "\"subtasks\": 4", "\"chosen\": [",
        "\"episodes\": 4", "\"mean_return\"", "\"tracking_error\"", "\"overhead_share\""})
    EXPECT_NE(line.find(k), std::string::npos) << k << " in " << line;
  for (const char* f : {"config.json", "progress.json", "transcript.jsonl", "curriculum.json",
                        "metrics.json", "timing.json", "report.html", "latest"})
    EXPECT_TRUE(fs::exists(d + "/" + f)) << f;
  for (int n = 1; n <= 4; ++n) {
    EXPECT_TRUE(fs::exists(d + "/subtask_" + std::to_string(n) + "/decision.json"));
    for (int k = 1; k <= 2; ++k)
      for (const char* f :
           {"reward.cpp", "goal.json", "compile.log", "train.csv", "stats.json", "policy.ckpt"})
        EXPECT_TRUE(fs::exists(d + "/subtask_" + std::to_string(n) + "/candidate_" +
                               std::to_string(k) + "/" + f))
            << n << "/" << k << "/" << f;
  }
  bool events = false;
  for (const auto& e : fs::directory_iterator(d))
    events |= e.path().filename().string().rfind("events.out.tfevents.", 0) == 0;
  EXPECT_TRUE(events);
  // Same flags, same seed: the same metrics as the baseline.
  expect_same_metrics_as_baseline(d);
}

void resume_and_compare(const std::string& d) {
  CommandResult r = run("run --resume " + d + " --threads 1");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("[run] resuming " + d), std::string::npos) << r.out;
  expect_same_metrics_as_baseline(d);
}

// Starts `curricullm ARGS` as a child (output discarded) and returns its pid.
pid_t spawn(const std::string& flags) {
  std::vector<std::string> args;
  std::istringstream in(flags);
  for (std::string a; in >> a;) args.push_back(a);
  pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv{const_cast<char*>(kBinary.c_str())};
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 1), dup2(null, 2);
    execv(kBinary.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

bool wait_for_file(const std::string& path) {
  auto start = std::chrono::steady_clock::now();
  while (!fs::exists(path) && std::chrono::steady_clock::now() - start < std::chrono::minutes(2))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  return fs::exists(path);
}

TEST(RunCli, KillNineAfterTheFirstDecisionThenResume) {
  baseline();
  std::string d = fresh_dir("kill_decision");
  pid_t pid = spawn("run " + kTiny + " --out " + d);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_file(d + "/subtask_1/decision.json"));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the run ended first";
  EXPECT_FALSE(fs::exists(d + "/metrics.json"));
  resume_and_compare(d);
}

TEST(RunCli, ASecondProcessCannotWorkOnALiveRun) {
  std::string d = fresh_dir("locked");
  // Long enough to be alive during the check; killed afterwards.
  pid_t pid = spawn("run --env ant --num-envs 16 --steps-per-subtask 10000000 --out " + d);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_file(d + "/transcript.jsonl"));  // created after the lock is taken
  CommandResult r = run("run --resume " + d);
  EXPECT_TRUE(curricullm::RunLock::held_by_another_process(d));  // what `experiment --plan` reports
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  EXPECT_FALSE(curricullm::RunLock::held_by_another_process(d));
  EXPECT_FALSE(curricullm::RunLock::held_by_another_process(d + "/no_such_run"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_EQ(r.out.substr(r.out.find("curricullm:")),
            "curricullm: error: run directory " + d + " is in use by another curricullm process (" +
                d + "/run.lock is locked)\n");
}

// The run kills itself with SIGKILL at a given point (CURRICULLM_TEST_KILL_AT), then resumes.
void kill_at_then_resume(const std::string& point, const std::string& name) {
  baseline();
  std::string d = fresh_dir("kill_" + name);
  CommandResult r = run("run " + kTiny + " --out " + d, "CURRICULLM_TEST_KILL_AT=" + point);
  ASSERT_EQ(r.code, 128 + SIGKILL) << r.out;
  EXPECT_NE(r.out.find("test hook: kill -9 at " + point), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(d + "/metrics.json") && point != "final");
  resume_and_compare(d);
}

TEST(RunCli, KillNineMidTrainingOfSubtask2ThenResume) {
  kill_at_then_resume("train:2:1", "train");
  // Killed in its first report, before its first resume point: the training unit is redone from
  // its start, with complete files and the same checkpoints as the uninterrupted run.
  const std::string d = fs::temp_directory_path().string() + "/curricullm_apps_run_kill_train";
  for (int k = 1; k <= 2; ++k) {
    const std::string c = "/subtask_2/candidate_" + std::to_string(k);
    EXPECT_EQ(slurp(d + c + "/policy.ckpt"), slurp(baseline() + c + "/policy.ckpt"));
    std::string csv = slurp(d + c + "/train.csv");
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3) << csv;  // header + 2 rollouts
  }
}

// The columns of a train.csv row that the learning determines (step .. the learner's losses),
// without the timing columns and wall_time.
std::vector<std::string> learning_columns(const std::string& csv) {
  std::vector<std::string> rows;
  std::istringstream in(csv);
  for (std::string line; std::getline(in, line);) {
    const size_t timing = line.find(",steps_per_s");
    if (timing != std::string::npos) {  // the header
      rows.push_back(line.substr(0, timing));
      continue;
    }
    // steps_per_s, the five time_*_s and wall_time: the last 7 cells.
    size_t cut = line.size();
    for (int i = 0; i < 7; ++i) cut = line.rfind(',', cut - 1);
    rows.push_back(line.substr(0, cut));
  }
  return rows;
}

std::vector<std::string> resume_files(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().rfind("resume_", 0) == 0)
      out.push_back(fs::relative(e.path(), dir).string());
  std::sort(out.begin(), out.end());
  return out;
}

// A long subtask killed mid-training goes on from its last resume point (every 10 % of it):
// the rows before it are the uninterrupted run's, the rest is trained again from the saved
// learners on new episodes, the same for any thread count.
TEST(RunCli, KillNineMidTrainingResumesFromTheLastResumePoint) {
  const std::string flags =
      "run --env ant --samples 2 --num-envs 16 --steps-per-subtask 3840 --final-steps 768 "
      "--eval-episodes 2 --eval-horizon 50 --final-episodes 4 --seed 1 --threads 1";
  const std::string whole = fresh_dir("resume_point_whole");
  ASSERT_EQ(run(flags + " --out " + whole).code, 0);
  EXPECT_TRUE(resume_files(whole).empty());
  const std::string d = fresh_dir("resume_point"), copy = fresh_dir("resume_point_copy");
  // Killed in the report of rollout 6 of 10, before that report's resume point is written.
  CommandResult killed = run(flags + " --out " + d, "CURRICULLM_TEST_KILL_AT=train:1:6");
  ASSERT_EQ(killed.code, 128 + SIGKILL) << killed.out;
  const std::vector<std::string> points = {
      "subtask_1/candidate_1/resume_1920.ckpt", "subtask_1/candidate_1/resume_1920.rows",
      "subtask_1/candidate_2/resume_1920.ckpt", "subtask_1/candidate_2/resume_1920.rows"};
  EXPECT_EQ(resume_files(d), points);
  fs::copy(d, copy, fs::copy_options::recursive);
  CommandResult resumed = run("run --resume " + d + " --threads 1");
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  EXPECT_NE(resumed.out.find("[run]   resuming at step 1920 of 3840 (the candidates' resume "
                             "points; their envs start new episodes)\n"),
            std::string::npos)
      << resumed.out;
  EXPECT_TRUE(resume_files(d).empty());
  // The run directory says so: progress.json per candidate, and the report.
  const std::string progress = slurp(d + "/progress.json");
  size_t count = 0;
  for (size_t at = progress.find("\"resumed_from\": 1920"); at != std::string::npos;
       at = progress.find("\"resumed_from\": 1920", at + 1))
    ++count;
  EXPECT_EQ(count, 2u) << progress;
  EXPECT_EQ(slurp(whole + "/progress.json").find("resumed_from"), std::string::npos);
  EXPECT_NE(slurp(d + "/report.html")
                .find("Training resumed at env step 1920 from a resume point (its envs started "
                      "new episodes there; not bitwise an uninterrupted run)."),
            std::string::npos);
  ASSERT_EQ(run("run --resume " + copy + " --threads 2").code, 0);
  for (int k = 1; k <= 2; ++k) {
    const std::string c = "/subtask_1/candidate_" + std::to_string(k);
    const std::vector<std::string> got = learning_columns(slurp(d + c + "/train.csv"));
    const std::vector<std::string> want = learning_columns(slurp(whole + c + "/train.csv"));
    ASSERT_EQ(got.size(), 11u);  // header + 10 rollouts
    ASSERT_EQ(want.size(), 11u);
    for (int r = 1; r <= 10; ++r)
      EXPECT_EQ(got[r].substr(0, got[r].find(',')), std::to_string(384 * r));
    // Rollouts 1-5 come from the resume point: the uninterrupted run's rows.
    EXPECT_EQ(std::vector<std::string>(got.begin(), got.begin() + 6),
              std::vector<std::string>(want.begin(), want.begin() + 6));
    EXPECT_NE(got[6], want[6]);  // new episodes from step 1920 on
    // The curve's points up to the resume point are the uninterrupted run's too.
    std::istringstream a(slurp(d + c + "/curve.csv")), b(slurp(whole + c + "/curve.csv"));
    std::string x, y;
    std::getline(a, x), std::getline(b, y);  // headers
    int before = 0;
    while (std::getline(a, x) && std::getline(b, y) && std::stoll(x) <= 1920) {
      EXPECT_EQ(x, y);
      ++before;
    }
    EXPECT_EQ(before, 4);  // lineage steps 0, 768, 1536 and 1920
    // Resuming is a function of the resume point: 1 and 2 threads give the same learner.
    EXPECT_EQ(slurp(d + c + "/policy.ckpt"), slurp(copy + c + "/policy.ckpt"));
    EXPECT_EQ(got, learning_columns(slurp(copy + c + "/train.csv")));
  }
  EXPECT_EQ(slurp(d + "/metrics.json"), slurp(copy + "/metrics.json"));
}

// A damaged resume point stops the resume naming the file and what to do; nothing is removed.
TEST(RunCli, ATruncatedResumePointIsNamed) {
  const std::string d = fresh_dir("resume_point_truncated");
  CommandResult killed = run(
      "run --env ant --method human --num-envs 16 --final-steps 3840 --final-episodes 4 --seed 1 "
      "--threads 1 --out " +
          d,
      "CURRICULLM_TEST_KILL_AT=train:1:6");
  ASSERT_EQ(killed.code, 128 + SIGKILL) << killed.out;
  const std::string rows = d + "/subtask_1/candidate_1/resume_1920.rows";
  ASSERT_TRUE(fs::exists(rows));
  fs::resize_file(rows, 100);
  CommandResult r = run("run --resume " + d + " --threads 1");
  EXPECT_EQ(r.code, 1) << r.out;
  const std::string want = "curricullm: error: " + rows + ": truncated (100 bytes, expected ";
  ASSERT_NE(r.out.find(want), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(") (a resume point of an interrupted training: delete " + d +
                       "/subtask_1/candidate_1/resume_* to train this candidate from its start)\n"),
            std::string::npos)
      << r.out;
  EXPECT_TRUE(fs::exists(rows));
  EXPECT_TRUE(fs::exists(d + "/subtask_1/candidate_1/resume_1920.ckpt"));
}

TEST(RunCli, KillNineAfterTheCurriculumAndAfterADesignThenResume) {
  kill_at_then_resume("curriculum", "curriculum");
  kill_at_then_resume("design:3", "design");
}

TEST(RunCli, KillNineMidEvaluationAfterALateDecisionAndAtTheEndThenResume) {
  kill_at_then_resume("eval:3", "eval");
  kill_at_then_resume("decision:4", "decision4");
  kill_at_then_resume("final", "final");
}

TEST(RunCli, ReplayOfARunsTranscriptReproducesTheRun) {
  std::string d = fresh_dir("replay");
  CommandResult r =
      run("run " + kTiny + " --llm replay:" + baseline() + "/transcript.jsonl --out " + d);
  ASSERT_EQ(r.code, 0) << r.out;
  for (int n = 1; n <= 4; ++n)
    EXPECT_EQ(slurp(d + "/subtask_" + std::to_string(n) + "/decision.json"),
              slurp(baseline() + "/subtask_" + std::to_string(n) + "/decision.json"));
  std::string a = slurp(d + "/metrics.json"), b = slurp(baseline() + "/metrics.json");
  // Everything but the LLM's label is the same.
  const std::string label = "\"llm\": \"builtin designer (no LLM)\"";
  ASSERT_NE(b.find(label), std::string::npos);
  EXPECT_NE(a.find("\"llm\": \"replay of " + baseline() + "/transcript.jsonl\""),
            std::string::npos);
  EXPECT_EQ(a.substr(a.find("\"algo\"")), b.substr(b.find("\"algo\"")));
}

// Refused before anything is written: the run directory is never created.
TEST(RunCli, AReplayRecordedForAnotherConfigurationIsRefusedAtTheStart) {
  std::string d = fresh_dir("replay_other");
  const std::string transcript = baseline() + "/transcript.jsonl";
  CommandResult r =
      run("run " + kTiny + " --max-tasks 2 --llm replay:" + transcript + " --out " + d);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_EQ(r.out.rfind("curricullm: replay: " + transcript +
                            " was recorded for another env or configuration: its curriculum "
                            "attempt 0 request differs from this run's in message ",
                        0),
            0u)
      << r.out;
  EXPECT_NE(r.out.find("(a replay needs the env, flags and prompts it was recorded with)\n"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(fs::exists(d));
}

TEST(RunCli, HandWrittenAntTranscriptRunsEndToEnd) {
  std::string d = fresh_dir("ant_jsonl");
  CommandResult r = run(
      "run --env ant --llm replay:" + std::string(CURRICULLM_SOURCE_DIR) +
      "/data/transcripts/ant.jsonl --samples 3 --num-envs 16 --steps-per-subtask 384 "
      "--final-steps 384 --eval-episodes 2 --eval-horizon 50 --final-episodes 4 --seed 1 --out " +
      d + " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(last_line(r.out).find("\"chosen\": [1,2,1,3]"), std::string::npos) << r.out;
  std::string curriculum = slurp(d + "/curriculum.json");
  for (const char* name : {"Stable standing", "Slow forward walking",
                           "Slow omnidirectional walking and turning", "Original task"})
    EXPECT_NE(curriculum.find(name), std::string::npos) << name;
  // Subtask 2's third task code left the outer bounds; its re-ask (attempt 1) was answered.
  std::string transcript = slurp(d + "/transcript.jsonl");
  EXPECT_NE(transcript.find("\"step\":\"taskcode\",\"subtask\":2,\"sample\":3,\"attempt\":1"),
            std::string::npos);
  EXPECT_NE(slurp(d + "/progress.json").find("\"evaluated\""), std::string::npos);
  EXPECT_EQ(slurp(d + "/progress.json").find("\"failed\""), std::string::npos);
  EXPECT_NE(slurp(d + "/subtask_4/decision.json").find("Agent 3 has the lowest tracking_error"),
            std::string::npos);
}

// --protocol paper end to end with the offline designer: recorded in config.json and the report,
// the Gym family's prompts asked, agents numbered from 0 and the decision mapped back.
TEST(RunCli, PaperProtocolRunsEndToEnd) {
  std::string d = fresh_dir("paper");
  CommandResult r =
      run("run --env point-reach --protocol paper --samples 2 --num-envs 4 --steps-per-subtask 256 "
          "--final-steps 256 --eval-episodes 2 --eval-horizon 20 --final-episodes 2 --max-tasks 2 "
          "--seed 1 --out " +
          d);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("protocol paper (gym family): the official code's prompt rules, agents "
                       "numbered from 0 and their statistics from one rollout of 7000 steps each"),
            std::string::npos)
      << r.out;
  EXPECT_NE(slurp(d + "/config.json").find("\"protocol\": \"paper\""), std::string::npos);
  EXPECT_NE(r.out.find("protocol paper: this run is below the paper's budget: the paper has no "
                       "budget for env 'point-reach'"),
            std::string::npos)
      << r.out;
  const std::string report = slurp(d + "/report.html");
  EXPECT_NE(report.find("; protocol paper; "), std::string::npos);
  // A goal env has a success test: its success rate is charted (the curve's and train.csv's).
  EXPECT_NE(report.find(">success_rate</text>"), std::string::npos);
  const std::string transcript = slurp(d + "/transcript.jsonl");
  EXPECT_NE(transcript.find("as maximising, minimising or setting one of the listed state"),
            std::string::npos);
  EXPECT_NE(transcript.find("2 agents, numbered from 0, were trained"), std::string::npos);
  EXPECT_NE(transcript.find("\\nAgent 0:\\n  position: ["), std::string::npos);
  EXPECT_EQ(transcript.find("Learn stability first"), std::string::npos);
  EXPECT_NE(transcript.find("Rollout statistics (one rollout of 7000 steps per agent):"),
            std::string::npos);
  EXPECT_EQ(transcript.find("success rate: "), std::string::npos);
  // The evaluator's "Agent k" (from 0) is stored 1-based like every decision.
  const std::string decision = slurp(d + "/subtask_1/decision.json");
  EXPECT_TRUE(decision.find("\"agent\": 1") != std::string::npos ||
              decision.find("\"agent\": 2") != std::string::npos)
      << decision;
  r = run("run --env pendulum --protocol paper --out " + fresh_dir("paper_pendulum"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out,
            "curricullm: --protocol paper applies to the paper's env families: goal-conditioned "
            "Gym envs (fetch-push, fetch-slide, antmaze-umaze, point-reach) and velocity-command "
            "locomotion (ant, humanoid-velocity); env 'pendulum' is neither\n");
}

TEST(RunCli, UsageErrors) {
  CommandResult r = run("run --env ant --method sac");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out,
            "curricullm: --method sac does not apply to env 'ant': it needs a goal-conditioned env "
            "(fetch-push, fetch-slide, antmaze-umaze, point-reach); methods for ant: curricullm, "
            "zeroshot, human\n");
  r = run("run --env humanoid-velocity --method her");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("--method her does not apply to env 'humanoid-velocity': it needs a "
                       "goal-conditioned env"),
            std::string::npos);
  r = run("run --resume " + baseline() + " --seed 3");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "curricullm: --resume takes the configuration from " + baseline() +
                       "/config.json; --seed cannot be given with it (only --threads, "
                       "--ranks-per-candidate, --llm-timeout, --llm-tries and --json)\n");
  // --sac was missing from the typed list this check had before walking the options.
  r = run("run --resume " + baseline() + " --sac lr=0.001");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "curricullm: --resume takes the configuration from " + baseline() +
                       "/config.json; --sac cannot be given with it (only --threads, "
                       "--ranks-per-candidate, --llm-timeout, --llm-tries and --json)\n");
  EXPECT_EQ(run("run --resume " + baseline() + " --threads 1 --json --llm-tries 2").code, 0);
  r = run("run --method human");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "curricullm: run: --env is required (or --resume DIR)\n");
  r = run("run --env nope");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("unknown env 'nope' (known: ant, "), std::string::npos) << r.out;
  // A transcript that does not read is named before the run directory is made, for every method
  // that asks an LLM (zeroshot's was read only once the directory existed, and exited 1).
  const std::string transcript = fresh_dir("bad_transcript") + ".jsonl";
  std::ofstream(transcript) << "{\"step\": \"taskcode\"}\nnot json\n";
  for (const char* method : {"curricullm", "zeroshot"}) {
    const std::string d = fresh_dir(std::string("bad_transcript_run_") + method);
    r = run("run --env ant --method " + std::string(method) + " --llm replay:" + transcript +
            " --out " + d);
    EXPECT_EQ(r.code, 2) << method;
    EXPECT_EQ(r.out, "curricullm: --llm replay:" + transcript +
                         ":1: no \"responses\" and no "
                         "\"error\"\n")
        << method;
    EXPECT_FALSE(fs::exists(d)) << method;
  }
  r = run("run --resume " + fresh_dir("missing"));
  EXPECT_EQ(r.code, 2);  // the directory given is an input, as train --resume's
  EXPECT_EQ(r.out, "curricullm: cannot resume " + fresh_dir("missing") + ": not a directory\n");
  r = run("run " + kTiny + " --out " + baseline());  // not empty: never overwritten
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("already exists and is not empty (use --resume " + baseline()),
            std::string::npos)
      << r.out;
}

// A run's config.json holds its resolved configuration; an edited value is refused by name
// before any work (final_episodes 0 failed after the training, naming --episodes; threads -7 was
// taken).
TEST(RunCli, ResumeRefusesAnEditedConfiguration) {
  const std::string stored = curricullm::testing::slurp(baseline() + "/config.json");
  const std::string kRefused = "its configuration is refused as `run` would refuse the flag: ";
  const std::pair<std::string, std::string> cases[] = {
      {"\"final_episodes\": 0",
       "\"final_episodes\" is 0, where a run writes 64 (the file holds the run's resolved "
       "configuration; it cannot be resumed as edited)"},
      {"\"eval_horizon\": 5000",
       "\"eval_horizon\" is 5000, where a run writes 1000 (the file holds the run's resolved "
       "configuration; it cannot be resumed as edited)"},
      {"\"threads\": -7", kRefused + "--threads must be >= 0"},
      {"\"samples\": 40", kRefused + "--samples must be in [1, 16] (got 40)"},
      {"\"temperature\": 7.5", kRefused + "--temperature must be in [0, 2] (got 7.5)"},
      {"\"num_envs\": 5000000", kRefused + "--num-envs must be <= 1000000 (got 5000000)"},
  };
  for (const auto& [edit, message] : cases) {
    SCOPED_TRACE(edit);
    const std::string d = fresh_dir("edited_config");
    fs::create_directories(d);
    fs::copy(baseline(), d, fs::copy_options::recursive);
    const std::string key = edit.substr(0, edit.find(':') + 1);
    std::string text = stored;
    const size_t at = text.find(key);
    ASSERT_NE(at, std::string::npos) << key;
    text.replace(at, text.find_first_of(",\n", at) - at, edit);
    std::ofstream(d + "/config.json", std::ios::trunc) << text;
    CommandResult r = run("run --resume " + d);
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_EQ(r.out, "curricullm: " + d + "/config.json: " + message + "\n");
  }
  // A run made before eval_every, curve_episodes and protocol were written still resumes (its
  // finished state is reported again).
  const std::string old = fresh_dir("older_config");
  fs::create_directories(old);
  fs::copy(baseline(), old, fs::copy_options::recursive);
  std::string text = stored;
  for (const std::string key : {"\"eval_every\"", "\"curve_episodes\"", "\"protocol\""}) {
    const size_t at = text.find(key);
    ASSERT_NE(at, std::string::npos) << key;
    const size_t line = text.rfind('\n', at);
    text.erase(line, text.find('\n', at) - line);
  }
  std::ofstream(old + "/config.json", std::ios::trunc) << text;
  CommandResult r = run("run --resume " + old);
  EXPECT_EQ(r.code, 0) << r.out;
}

TEST(RunCli, OnATerminalProgressIsOneLiveStatusLine) {
  std::string d = fresh_dir("tty");
  // script(1) gives the run a pseudo-terminal.
  std::string cmd = "script -qec '" + kBinary +
                    " run --env ant --method human --num-envs 4 --steps-per-subtask 192 "
                    "--final-steps 192 --eval-episodes 1 --eval-horizon 10 --final-episodes 1 "
                    "--out " +
                    d + "' /dev/null";
  CommandResult r = curricullm::testing::run_command(cmd);
  const std::string& out = r.out;
  ASSERT_EQ(r.code, 0) << out;
  EXPECT_NE(out.find("\r\x1b[K[run] subtask 1/1 training 1 candidate(s): 96/192 steps each, "),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("\r\x1b[K[run] subtask 1/1 training 1 candidate(s): 192/192 steps each, "),
            std::string::npos);
  EXPECT_NE(out.find(" env steps/s in all, run's training ETA "), std::string::npos) << out;
  EXPECT_EQ(out.find("[run]   subtask 1/1 training"), std::string::npos);  // no log lines
}

TEST(RunCli, AFlagGivenTwiceTakesItsLastValue) {  // scripts/demo passes defaults first
  std::string d = fresh_dir("twice");
  CommandResult r =
      run("run --env ant --method human --num-envs 4 --steps-per-subtask 96 "
          "--final-steps 96 --eval-episodes 1 --eval-horizon 10 --final-episodes 1 "
          "--seed 1 --seed 5 --out " +
          d);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(slurp(d + "/config.json").find("\"seed\": 5,"), std::string::npos);
  // The closing time line splits evaluation rollouts from the loop's own overhead.
  EXPECT_TRUE(std::regex_search(
      r.out, std::regex(R"(\ntime: [0-9.]+ s \(training [0-9.]+ s, LLM [0-9.]+ s, evaluation )"
                        R"([0-9.]+ s, compile [0-9.]+ s\); without LLM calls: evaluation )"
                        R"(rollouts [0-9.]+%, other loop overhead [0-9.]+%\n)")))
      << r.out;
}

TEST(EvalCli, EvaluatesASavedPolicyDeterministically) {
  std::string policy = baseline() + "/latest";
  CommandResult a = run("eval --env ant --policy " + policy + " --episodes 3 --horizon 40 --json");
  ASSERT_EQ(a.code, 0) << a.out;
  std::string line = last_line(a.out);
  for (const char* k : {"\"env\": \"ant\"", "\"episodes\": 3", "\"horizon\": 40", "\"mean_return\"",
                        "\"episode_length\"", "\"tracking_error\"", "\"yaw_rate_error_std\"",
                        "\"termination_timeout\""})
    EXPECT_NE(line.find(k), std::string::npos) << k << " in " << line;
  CommandResult b =
      run("eval --env ant --policy " + policy + " --episodes 3 --horizon 40 --json --threads 1");
  EXPECT_EQ(a.out, b.out);
  CommandResult wrong = run("eval --env pendulum --policy " + policy);
  EXPECT_EQ(wrong.code, 2);
  EXPECT_EQ(wrong.out,
            "curricullm: --policy " + policy + ": was trained on 'ant', not 'pendulum'\n");
  CommandResult missing = run("eval --env ant --policy /nonexistent.ckpt");
  EXPECT_EQ(missing.code, 2);
  EXPECT_EQ(missing.out, "curricullm: --policy /nonexistent.ckpt: no such file\n");
}

// --sample-actions: the policy's distribution, seeded by --seed, the same for any thread count.
TEST(EvalCli, SampledActionsAreSeededAndIndependentOfThreads) {
  const std::string policy = baseline() + "/latest";
  const std::string eval =
      "eval --env ant --policy " + policy + " --episodes 3 --horizon 40 --json";
  CommandResult mean = run(eval + " --seed 4"),
                a = run(eval + " --seed 4 --sample-actions --threads 1"),
                b = run(eval + " --seed 4 --sample-actions --threads 2"),
                other = run(eval + " --seed 5 --sample-actions");
  ASSERT_EQ(a.code, 0) << a.out;
  EXPECT_EQ(last_line(a.out), last_line(b.out));
  EXPECT_NE(a.out.find(policy + " on ant (target task, sampled actions): "), std::string::npos)
      << a.out;
  EXPECT_NE(mean.out.find(policy + " on ant (target task, mean actions): "), std::string::npos)
      << mean.out;
  EXPECT_NE(last_line(a.out).find("\"actions\": \"sampled\""), std::string::npos);
  EXPECT_NE(last_line(mean.out).find("\"actions\": \"mean\""), std::string::npos);
  auto metrics = [](const std::string& line) { return line.substr(line.find("\"episodes\"")); };
  EXPECT_NE(metrics(last_line(a.out)), metrics(last_line(mean.out)));
  EXPECT_NE(metrics(last_line(a.out)), metrics(last_line(other.out)));
}

// --goal: the target's own ranges give the target evaluation; a fixed command gives another.
TEST(EvalCli, EvaluatesOnGivenGoalRanges) {
  const std::string policy = baseline() + "/latest", dir = fresh_dir("eval_goal");
  fs::create_directories(dir);
  auto write_text = [](const std::string& path, const std::string& text) {
    std::ofstream(path) << text;
  };
  const std::string same = dir + "/same.txt", fixed = dir + "/fixed.txt", bad = dir + "/bad.txt";
  write_text(same, "lin_vel_x: [-1, 1]\nlin_vel_y: [-1, 1]\n");  // ang_vel_z keeps its target
  write_text(fixed, "lin_vel_x: [0.5, 0.5]\nlin_vel_y: [0, 0]\nang_vel_z: [0, 0]\n");
  write_text(bad, "lin_vel_x: [-3, 1]\n");
  const std::string eval =
      "eval --env ant --policy " + policy + " --episodes 3 --horizon 40 --json";
  CommandResult target = run(eval), a = run(eval + " --goal " + same),
                b = run(eval + " --goal " + fixed);
  ASSERT_EQ(a.code, 0) << a.out;
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_NE(a.out.find(policy + " on ant (goal ranges of " + same + ", mean actions): "),
            std::string::npos)
      << a.out;
  EXPECT_NE(last_line(a.out).find("\"goals\": \"" + same + "\""), std::string::npos);
  // Everything after the "goals" field is the target evaluation's, byte for byte.
  auto metrics = [](const std::string& line) { return line.substr(line.find("\"episodes\"")); };
  EXPECT_EQ(metrics(last_line(a.out)), metrics(last_line(target.out)));
  EXPECT_NE(metrics(last_line(b.out)), metrics(last_line(target.out)));
  CommandResult wrong = run(eval + " --goal " + bad);
  EXPECT_EQ(wrong.code, 2);
  EXPECT_EQ(wrong.out,
            "curricullm: " + bad +
                ":1: goal 'lin_vel_x': range [-3, 1] exceeds the outer bounds [-1, 1]\n");
}

TEST(ReportCli, WritesASelfContainedPage) {
  std::string d = baseline();
  fs::remove(d + "/report.html");
  CommandResult r = run("report " + d);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out, "wrote " + d + "/report.html\n");
  std::string html = slurp(d + "/report.html");
  for (const char* s :
       {"<!DOCTYPE html>", "id=\"curriculum\"", "id=\"final-metrics\"", "id=\"subtask-4\"",
        "id=\"candidate-2-1\"", "<polyline", "<pre>", "Decision: Agent"})
    EXPECT_NE(html.find(s), std::string::npos) << s;
  EXPECT_EQ(html.find("<script"), std::string::npos);
  CommandResult bad = run("report /tmp");
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(bad.out,
            "curricullm: /tmp is neither a run directory (no config.json) nor an experiment (no "
            "experiment.json)\n");
  // A damaged file (the writers replace files atomically, so one that does not parse is not
  // half-written) is named on stderr and at the top of the page, not shown as "not finished".
  const std::string damaged = fresh_dir("damaged_report");
  fs::copy(d, damaged, fs::copy_options::recursive);
  std::ofstream(damaged + "/metrics.json", std::ios::trunc);
  CommandResult warned = run("report " + damaged);
  EXPECT_EQ(warned.code, 0) << warned.out;
  EXPECT_EQ(warned.out, "curricullm: report: could not read " + damaged +
                            "/metrics.json: not valid JSON (The document is empty. at offset 0) "
                            "(shown as missing)\nwrote " +
                            damaged + "/report.html\n");
  EXPECT_NE(slurp(damaged + "/report.html")
                .find("<li>" + damaged + "/metrics.json: not valid JSON (The document is empty."),
            std::string::npos);
  CommandResult out = run("report " + d + " --out /tmp/curricullm_report_out");
  EXPECT_EQ(out.code, 2);
  EXPECT_EQ(out.out, "curricullm: report: --out applies to experiments (" + d +
                         " is a run directory; its report.html goes into it)\n");
}

}  // namespace
