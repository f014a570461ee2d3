// `mpirun -np 2 curricullm train`: data-parallel PPO gives bitwise the checkpoint of one rank
// with the same shards, fine-tunes read the checkpoint on rank 0 only, bad splits and verbs
// that do not scale out are refused by name, and a killed rank ends the job naming it.
// Skipped (with the reason) only when mpirun is not installed or the build has no MPI.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/cli_runner.h"

namespace {

using curricullm::testing::CommandResult;
using curricullm::testing::run_command;
using curricullm::testing::run_curricullm;
using curricullm::testing::slurp;

const std::string kBinary = std::string(CURRICULLM_BINARY_DIR) + "/apps/curricullm";

// OpenMPI's shared-memory transport copies between ranks with process_vm_readv (CMA), which
// containers without ptrace rights refuse; plain copies work everywhere. Inherited by every
// mpirun below (an explicit setting in the environment wins).
const bool kPlainSharedMemory = setenv("OMPI_MCA_btl_vader_single_copy_mechanism", "none", 0) == 0;

// Why MPI tests cannot run here, or "" when they can.
std::string mpi_missing() {
  if (run_command("command -v mpirun >/dev/null 2>&1").code != 0) return "mpirun is not installed";
  if (run_curricullm("--help").out.find("MPI scale-out: on") == std::string::npos)
    return "this build has no MPI";
  return "";
}

// `transport`: extra mpirun options, e.g. kTcpLoopback.
CommandResult mpirun(int ranks, const std::string& args, const std::string& transport = "") {
  const std::string root = geteuid() == 0 ? " --allow-run-as-root" : "";
  return run_command("mpirun --oversubscribe" + root + transport + " -np " + std::to_string(ranks) +
                     " " + kBinary + " " + args + " 2>&1");
}

// The transport ranks on different hosts use (TCP), over loopback, instead of shared memory.
const std::string kTcpLoopback = " --mca btl tcp,self --mca btl_tcp_if_include lo";

std::string fresh_dir(const std::string& name) {
  std::string d = std::filesystem::temp_directory_path().string() + "/curricullm_mpi_" + name;
  std::filesystem::remove_all(d);
  return d;
}

// The columns of train.csv that learning decides (step, losses), not the timings.
std::string learning_columns(const std::string& csv, int first, int last) {
  std::string out, line;
  std::istringstream in(csv);
  while (std::getline(in, line)) {
    int column = 0;
    std::string cell;
    std::istringstream cells(line);
    while (std::getline(cells, cell, ',')) {
      if (column == 0 || (column >= first && column <= last)) out += cell + ",";
      ++column;
    }
    out += "\n";
  }
  return out;
}

#define SKIP_WITHOUT_MPI()                                \
  do {                                                    \
    const std::string why = mpi_missing();                \
    if (!why.empty()) GTEST_SKIP() << why << ": skipped"; \
  } while (0)

TEST(MpiTrain, TwoRanksGiveTheCheckpointOfOneRankWithTwoShards) {
  SKIP_WITHOUT_MPI();
  const std::string one = fresh_dir("one"), two = fresh_dir("two");
  const std::string flags = " --env ant --human --num-envs 32 --steps 3072 --seed 3 ";
  CommandResult a = run_curricullm("train" + flags + "--threads 2 --shards 2 --out " + one);
  ASSERT_EQ(a.code, 0) << a.out;
  CommandResult b = mpirun(2, "train" + flags + "--threads 1 --out " + two + " --json");
  ASSERT_EQ(b.code, 0) << b.out;
  const std::string ckpt = slurp(one + "/policy.ckpt");
  ASSERT_FALSE(ckpt.empty());
  EXPECT_TRUE(ckpt == slurp(two + "/policy.ckpt")) << "policy.ckpt differs";
  // Losses (columns 7-14 from 0: surrogate_loss .. bounds_loss) are the same numbers; rank 0
  // printed once.
  EXPECT_EQ(learning_columns(slurp(one + "/train.csv"), 7, 14),
            learning_columns(slurp(two + "/train.csv"), 7, 14));
  EXPECT_NE(b.out.find("\"env_steps\": 3072"), std::string::npos) << b.out;
  size_t printed = 0;
  for (size_t at = b.out.find("trained ppo on ant"); at != std::string::npos;
       at = b.out.find("trained ppo on ant", at + 1))
    ++printed;
  EXPECT_EQ(printed, 1u) << b.out;

  // A fine-tune on 2 ranks (rank 0 reads the checkpoint and sends it) = 1 rank, 2 shards; the
  // ranks talk over TCP (the multi-host path) this time.
  const std::string tuned_one = fresh_dir("tuned_one"), tuned_two = fresh_dir("tuned_two");
  const std::string tune =
      " --env ant --human --num-envs 32 --steps 1536 --seed 4 --init " + one + "/policy.ckpt ";
  CommandResult c = run_curricullm("train" + tune + "--threads 1 --shards 2 --out " + tuned_one);
  ASSERT_EQ(c.code, 0) << c.out;
  CommandResult d = mpirun(2, "train" + tune + "--threads 1 --out " + tuned_two, kTcpLoopback);
  ASSERT_EQ(d.code, 0) << d.out;
  EXPECT_TRUE(slurp(tuned_one + "/policy.ckpt") == slurp(tuned_two + "/policy.ckpt"))
      << "fine-tuned policy.ckpt differs";
}

// Data-parallel SAC with HER (each rank its own replay of its envs) = 1 rank with 2 shards.
TEST(MpiTrain, TwoRanksOfHerSacGiveTheCheckpointOfOneRankWithTwoShards) {
  SKIP_WITHOUT_MPI();
  const std::string one = fresh_dir("her_one"), two = fresh_dir("her_two");
  const std::string flags =
      " --env fetch-push --human --algo sac --her --preset robotics --num-envs 4 --steps 2400 "
      "--seed 2 ";
  CommandResult a = run_curricullm("train" + flags + "--threads 2 --shards 2 --out " + one);
  ASSERT_EQ(a.code, 0) << a.out;
  CommandResult b = mpirun(2, "train" + flags + "--threads 1 --out " + two);
  ASSERT_EQ(b.code, 0) << b.out;
  const std::string ckpt = slurp(one + "/policy.ckpt");
  ASSERT_FALSE(ckpt.empty());
  EXPECT_TRUE(ckpt == slurp(two + "/policy.ckpt")) << "policy.ckpt differs";
  // The losses (columns 9-12 from 0: critic_loss .. ent_coef_loss) are the same numbers.
  EXPECT_EQ(learning_columns(slurp(one + "/train.csv"), 9, 12),
            learning_columns(slurp(two + "/train.csv"), 9, 12));
}

TEST(MpiTrain, SplitsThatDoNotFitAndOneRankVerbsAreRefused) {
  SKIP_WITHOUT_MPI();
  CommandResult odd = mpirun(2,
                             "train --env pendulum --human --num-envs 30 --shards 3 "
                             "--steps 100 --out " +
                                 fresh_dir("odd"));
  EXPECT_EQ(odd.code, 2) << odd.out;
  EXPECT_NE(odd.out.find("curricullm: train: --shards 3 does not split over 2 ranks (give a "
                         "multiple of the rank count)"),
            std::string::npos)
      << odd.out;
  EXPECT_NE(odd.out.find("curricullm: rank 0 of 2 failed (exit 2); ending the job"),
            std::string::npos)
      << odd.out;
  CommandResult envs = mpirun(2,
                              "train --env pendulum --human --num-envs 30 --shards 4 "
                              "--steps 100 --out " +
                                  fresh_dir("envs"));
  EXPECT_NE(envs.out.find("curricullm: train: --num-envs 30 does not split into 4 equal shards"),
            std::string::npos)
      << envs.out;
  CommandResult sac =
      mpirun(2, "train --env pendulum --human --algo sac --steps 100 --out " + fresh_dir("sac"));
  EXPECT_NE(sac.out.find("curricullm: train: --num-envs 1 does not split into 2 equal shards"),
            std::string::npos)
      << sac.out;
  CommandResult verb = mpirun(2, "envs");
  EXPECT_EQ(verb.code, 2) << verb.out;
  EXPECT_NE(verb.out.find("curricullm: this verb runs on one rank; under mpirun with 2 ranks "
                          "only run, train and bench scale run"),
            std::string::npos)
      << verb.out;
}

// mpirun ends the job when a rank dies and names it; nothing hangs.
TEST(MpiTrain, AKilledRankEndsTheJobNamingIt) {
  SKIP_WITHOUT_MPI();
  const std::string out = fresh_dir("killed");
  const std::string root = geteuid() == 0 ? " --allow-run-as-root" : "";
  // Rank 1 is found by its environment (OpenMPI sets OMPI_COMM_WORLD_RANK) once train.csv has a
  // row, and killed with SIGKILL.
  const std::string script =
      "timeout 120 mpirun --oversubscribe" + root + " -np 2 " + kBinary +
      " train --env ant --human --num-envs 32 --steps 10000000 --threads 1 --out " + out + " > " +
      out +
      ".log 2>&1 & job=$!; "
      "for i in $(seq 600); do [ $(cat " +
      out +
      "/train.csv 2>/dev/null | wc -l) -ge 2 ] "
      "&& break; sleep 0.1; done; "
      "for p in $(pgrep -f 'curricullm train --env ant --human --num-envs 32 --steps 10000000'); "
      "do if tr '\\0' '\\n' < /proc/$p/environ 2>/dev/null | grep -qx OMPI_COMM_WORLD_RANK=1; "
      "then kill -9 $p; fi; done; wait $job; echo \"exit $?\"; cat " +
      out + ".log";
  CommandResult r = run_command(script);
  EXPECT_EQ(r.out.find("exit 0"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("exit 124"), std::string::npos) << "the job hung: " << r.out;
  EXPECT_NE(r.out.find("process rank 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("exited on signal 9"), std::string::npos) << r.out;
}

// The files of a run directory that its learning decides (not times, dates, thread counts).
std::vector<std::string> learned_files(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string name = e.path().filename().string();
    for (const char* kept : {"metrics.json", "policy.ckpt", "stats.json", "curve.csv",
                             "decision.json", "goal.json", "reward.cpp", "curriculum.json"})
      if (name == kept) out.push_back(std::filesystem::relative(e.path(), dir).string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

const std::string kSmallRun =
    " --env ant --method curricullm --samples 3 --max-tasks 2 --num-envs 8 "
    "--steps-per-subtask 768 --final-steps 768 --eval-episodes 2 --eval-horizon 40 "
    "--final-episodes 4 --curve-episodes 2 --seed 5 ";

// K = 3 candidates on 2 ranks (rank 0 trains candidate 1, rank 1 candidates 2 and 3): the run
// directory is the one-rank run's, file for file.
TEST(MpiRun, CandidatesAcrossTwoRanksGiveTheOneRankRunDirectory) {
  SKIP_WITHOUT_MPI();
  const std::string one = fresh_dir("run_one"), two = fresh_dir("run_two");
  CommandResult a = run_curricullm("run" + kSmallRun + "--threads 2 --out " + one);
  ASSERT_EQ(a.code, 0) << a.out;
  CommandResult b = mpirun(2, "run" + kSmallRun + "--threads 1 --out " + two + " --json");
  ASSERT_EQ(b.code, 0) << b.out;
  const std::vector<std::string> files = learned_files(one);
  EXPECT_EQ(files, learned_files(two));
  EXPECT_GE(files.size(), 20u);  // 2 subtasks x 3 candidates x (policy, stats, goal, reward)
  for (const std::string& f : files)
    EXPECT_TRUE(slurp(one + "/" + f) == slurp(two + "/" + f)) << f << " differs";
  // train.csv: the same rows up to the timing columns (ant: columns 0-14 of 22).
  for (const char* c : {"subtask_1/candidate_1", "subtask_1/candidate_3", "subtask_2/candidate_2"})
    EXPECT_EQ(learning_columns(slurp(one + "/" + c + "/train.csv"), 1, 14),
              learning_columns(slurp(two + "/" + c + "/train.csv"), 1, 14))
        << c;
}

// The same for a SAC run (point-reach: SAC with its replay, K = 3 on 2 ranks).
TEST(MpiRun, SacCandidatesAcrossTwoRanksGiveTheOneRankRunDirectory) {
  SKIP_WITHOUT_MPI();
  const std::string flags =
      " --env point-reach --method curricullm --samples 3 --max-tasks 2 --num-envs 4 "
      "--steps-per-subtask 1200 --final-steps 1200 --eval-episodes 2 --final-episodes 4 "
      "--curve-episodes 2 --seed 2 ";
  const std::string one = fresh_dir("sac_one"), two = fresh_dir("sac_two");
  CommandResult a = run_curricullm("run" + flags + "--threads 2 --out " + one);
  ASSERT_EQ(a.code, 0) << a.out;
  CommandResult b = mpirun(2, "run" + flags + "--threads 1 --out " + two);
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_NE(slurp(one + "/config.json").find("\"algo\": \"sac\""), std::string::npos);
  const std::vector<std::string> files = learned_files(one);
  EXPECT_EQ(files, learned_files(two));
  EXPECT_GE(files.size(), 20u);
  for (const std::string& f : files)
    EXPECT_TRUE(slurp(one + "/" + f) == slurp(two + "/" + f)) << f << " differs";
}

// `experiment --launcher "mpirun ... -np 2"` runs every run across 2 ranks: the same results.
TEST(MpiExperiment, ALauncherSpreadsEveryRunAndChangesNoResult) {
  SKIP_WITHOUT_MPI();
  const std::string root = geteuid() == 0 ? " --allow-run-as-root" : "";
  const std::string flags =
      " --env point-reach --methods curricullm,sac --seeds 1 --num-envs 4 --steps-per-subtask "
      "1200 --final-steps 1200 --eval-episodes 2 --final-episodes 4 --curve-episodes 2 "
      "--max-tasks 2 --threads 1 ";
  const std::string one = fresh_dir("exp_one"), two = fresh_dir("exp_two");
  CommandResult a = run_curricullm("experiment" + flags + "--out " + one);
  ASSERT_EQ(a.code, 0) << a.out;
  CommandResult b = run_curricullm("experiment" + flags + "--out " + two +
                                   " --launcher 'mpirun --oversubscribe" + root + " -np 2'");
  ASSERT_EQ(b.code, 0) << b.out;
  for (const char* run : {"curricullm__seed1", "sac__seed1"}) {
    const std::string m = slurp(one + "/runs/" + run + "/metrics.json");
    ASSERT_FALSE(m.empty()) << run;
    EXPECT_EQ(m, slurp(two + "/runs/" + run + "/metrics.json")) << run;
  }
  // The launcher really spread the run: its log says so (the plain one's does not).
  EXPECT_NE(slurp(two + "/runs/curricullm__seed1.log").find(", across 2 ranks)"),
            std::string::npos);
  EXPECT_EQ(slurp(one + "/runs/curricullm__seed1.log").find("across"), std::string::npos);
}

// A rank killed during training ends the job naming it; `--resume` on one rank finishes the run
// with the metrics.json of an uninterrupted run.
TEST(MpiRun, AKilledRankEndsTheRunAndResumeOnOneRankFinishesIt) {
  SKIP_WITHOUT_MPI();
  const std::string whole = fresh_dir("run_whole"), killed = fresh_dir("run_killed");
  const std::string run =
      " --env ant --method curricullm --samples 3 --max-tasks 1 "
      "--num-envs 8 --final-steps 19200 --eval-episodes 2 --eval-horizon 40 "
      "--final-episodes 4 --curve-episodes 0 --seed 6 ";
  CommandResult a = run_curricullm("run" + run + "--threads 2 --out " + whole);
  ASSERT_EQ(a.code, 0) << a.out;
  const std::string root = geteuid() == 0 ? " --allow-run-as-root" : "";
  const std::string log = killed + ".log";
  const std::string script =
      "timeout 120 mpirun --oversubscribe" + root + " -np 2 " + kBinary + " run" + run +
      "--threads 1 --out " + killed + " > " + log +
      " 2>&1 & job=$!; "
      "for i in $(seq 600); do grep -q 'training 3 candidate' " +
      log +
      " 2>/dev/null && break; sleep 0.1; done; sleep 1; "
      "for p in $(pgrep -f 'curricullm run --env ant --method curricullm --samples 3 --max-tasks "
      "1 --num-envs 8 --final-steps 19200'); do if tr '\\0' '\\n' < /proc/$p/environ "
      "2>/dev/null | grep -qx OMPI_COMM_WORLD_RANK=1; then kill -9 $p; fi; done; "
      "wait $job; echo \"exit $?\"; cat " +
      log;
  CommandResult k = run_command(script);
  EXPECT_EQ(k.out.find("exit 0"), std::string::npos) << k.out;
  EXPECT_EQ(k.out.find("exit 124"), std::string::npos) << "the job hung: " << k.out;
  EXPECT_NE(k.out.find("process rank 1"), std::string::npos) << k.out;
  EXPECT_FALSE(std::filesystem::exists(killed + "/metrics.json"));
  CommandResult resumed = run_curricullm("run --resume " + killed + " --threads 2");
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  const std::string metrics = slurp(whole + "/metrics.json");
  ASSERT_FALSE(metrics.empty());
  EXPECT_EQ(metrics, slurp(killed + "/metrics.json"));
}

}  // namespace
