// `mpirun -np 2 curricullm train`: data-parallel PPO gives bitwise the checkpoint of one rank
// with the same shards, fine-tunes read the checkpoint on rank 0 only, bad splits and verbs
// that do not scale out are refused by name, and a killed rank ends the job naming it.
// Skipped (with the reason) only when mpirun is not installed or the build has no MPI.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>

#include <algorithm>
#include <filesystem>
#include <fstream>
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

// A usage error: exit 2 and `text` in the output.
void expect_refused(const CommandResult& r, const std::string& text) {
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find(text), std::string::npos) << "wanted: " << text << "\ngot: " << r.out;
}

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

// Two hosts, as far as this machine can have them: two network namespaces joined by a veth pair
// (10.231.N.1 and .2), mpirun started in the first with a hostfile of both addresses and an rsh
// agent that starts the second host's daemon (orted) in the second namespace instead of over
// ssh. The ranks share no loopback and no shared memory: the daemons and the ranks talk over
// TCP between the namespaces, as on two hosts. The checkpoint is the one-rank --shards 2 one.
// Needs root and `ip` (iproute2); skipped, saying why, where namespaces cannot be made.
TEST(MpiTrain, TwoRanksInTwoNetworkNamespacesGiveTheOneRankCheckpoint) {
  SKIP_WITHOUT_MPI();
  const std::string tag = std::to_string(getpid() % 100000), net = std::to_string(getpid() % 250);
  const std::string a = "cla" + tag, b = "clb" + tag, dir = fresh_dir("netns");
  std::filesystem::create_directories(dir);
  if (geteuid() != 0 || run_command("ip netns add " + a + " 2>&1").code != 0)
    GTEST_SKIP() << "network namespaces cannot be made here (needs root and iproute2): skipped";
  const std::string host_a = "10.231." + net + ".1", host_b = "10.231." + net + ".2";
  {
    std::ofstream agent(dir + "/agent");
    agent << "#!/bin/sh\nhost=$1; shift\n"
          << "case $host in " << host_b << ") ns=" << b << ";; *) ns=" << a << ";; esac\n"
          << "exec ip netns exec $ns sh -c \"$*\"\n";
    std::ofstream hosts(dir + "/hosts");
    hosts << host_a << " slots=1\n" << host_b << " slots=1\n";
  }
  std::filesystem::permissions(dir + "/agent", std::filesystem::perms::owner_all);
  const std::string setup =
      "ip netns add " + b + " && ip link add va" + tag + " type veth peer name vb" + tag +
      " && ip link set va" + tag + " netns " + a + " && ip link set vb" + tag + " netns " + b +
      " && ip -n " + a + " addr add " + host_a + "/24 dev va" + tag + " && ip -n " + b +
      " addr add " + host_b + "/24 dev vb" + tag + " && ip -n " + a + " link set va" + tag +
      " up && ip -n " + b + " link set vb" + tag + " up && ip -n " + a +
      " link set lo up && ip -n " + b + " link set lo up";
  const std::string flags = " --env ant --human --num-envs 32 --steps 3072 --seed 3 ";
  const std::string subnet = "10.231." + net + ".0/24";
  CommandResult two =
      run_command("(" + setup + ") 2>&1 && timeout 120 ip netns exec " + a +
                  " mpirun --allow-run-as-root --hostfile " + dir + "/hosts --mca plm_rsh_agent " +
                  dir + "/agent --mca btl tcp,self --mca btl_tcp_if_include " + subnet +
                  " --mca oob_tcp_if_include " + subnet + " -np 2 " + kBinary + " train" + flags +
                  "--threads 1 --out " + dir + "/two 2>&1; echo \"exit $?\"; ip netns del " + a +
                  "; ip netns del " + b);
  EXPECT_NE(two.out.find("exit 0\n"), std::string::npos) << two.out;
  CommandResult one =
      run_curricullm("train" + flags + "--threads 2 --shards 2 --out " + dir + "/one");
  ASSERT_EQ(one.code, 0) << one.out;
  const std::string ckpt = slurp(dir + "/one/policy.ckpt");
  ASSERT_FALSE(ckpt.empty());
  EXPECT_TRUE(ckpt == slurp(dir + "/two/policy.ckpt")) << "policy.ckpt differs";
}

// bench scale's analytic split of the communication is what core/cluster.h counted: per PPO
// iteration 20 gradient allreduces, 47 gathers and 24 step agreements (times are not checked).
TEST(MpiBench, ScaleCountsTheCollectivesItsModelAssumes) {
  SKIP_WITHOUT_MPI();
  CommandResult r = mpirun(2,
                           "bench scale --env pendulum --num-envs 16 --iterations 1 --repeats 1 "
                           "--json",
                           " --bind-to none");
  ASSERT_EQ(r.code, 0) << r.out;
  auto number = [&](const std::string& key) {
    const size_t at = r.out.find("\"" + key + "\": ");
    if (at == std::string::npos) return int64_t{-1};
    return static_cast<int64_t>(std::stoll(r.out.substr(at + key.size() + 4)));
  };
  EXPECT_EQ(number("gradient_allreduces_per_iteration"), 20) << r.out;
  EXPECT_EQ(number("gathers_per_iteration"), 47) << r.out;
  EXPECT_EQ(number("step_agreements_per_iteration"), 24) << r.out;
  EXPECT_EQ(number("collectives_per_iteration"), 20 + 47 + 24) << r.out;
  EXPECT_EQ(number("bytes_per_iteration"),
            number("gradient_bytes_per_iteration") + number("gather_bytes_per_iteration") + 24 * 8)
      << r.out;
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
  expect_refused(odd,
                 "curricullm: train: --shards 3 does not split over 2 ranks (give a "
                 "multiple of the rank count)");
  EXPECT_NE(odd.out.find("curricullm: rank 0 of 2 failed (exit 2); ending the job"),
            std::string::npos)
      << odd.out;
  CommandResult envs = mpirun(2,
                              "train --env pendulum --human --num-envs 30 --shards 4 "
                              "--steps 100 --out " +
                                  fresh_dir("envs"));
  expect_refused(envs, "curricullm: train: --num-envs 30 does not split into 4 equal shards");
  CommandResult sac =
      mpirun(2, "train --env pendulum --human --algo sac --steps 100 --out " + fresh_dir("sac"));
  expect_refused(sac, "curricullm: train: --num-envs 1 does not split into 2 equal shards");
  CommandResult verb = mpirun(2, "envs");
  expect_refused(verb,
                 "curricullm: this verb runs on one rank; under mpirun with 2 ranks "
                 "only run, train, experiment and bench scale run");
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

// `experiment --launcher "mpirun ... -np 2"` runs every run across 2 ranks, and so does
// `mpirun -np 2 curricullm experiment`: the same results.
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

  // `mpirun -np 2 curricullm experiment`: rank 0 runs each run in its own process, one at a
  // time, its candidates across both ranks; the same results again, and results.json too.
  const std::string three = fresh_dir("exp_three");
  CommandResult c = mpirun(2, "experiment" + flags + "--out " + three);
  ASSERT_EQ(c.code, 0) << c.out;
  EXPECT_NE(c.out.find("started curricullm__seed1 across 2 ranks"), std::string::npos) << c.out;
  for (const char* run : {"curricullm__seed1", "sac__seed1"})
    EXPECT_EQ(slurp(one + "/runs/" + run + "/metrics.json"),
              slurp(three + "/runs/" + run + "/metrics.json"))
        << run;
  EXPECT_NE(slurp(three + "/runs/curricullm__seed1.log").find(", across 2 ranks)"),
            std::string::npos);
  auto without_times = [](const std::string& csv) {  // results.csv less its wall_s rows
    std::string out, line;
    std::istringstream in(csv);
    while (std::getline(in, line))
      if (line.find(",wall_s,") == std::string::npos) out += line + "\n";
    return out;
  };
  const std::string results = without_times(slurp(one + "/results.csv"));
  EXPECT_GT(results.size(), 1000u);
  EXPECT_EQ(results, without_times(slurp(three + "/results.csv")));
  // Re-running it finds every run finished.
  CommandResult again = mpirun(2, "experiment" + flags + "--out " + three);
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("2 runs, 2 already finished, 0 completed now, 0 failed"),
            std::string::npos)
      << again.out;
  CommandResult jobs = mpirun(2, "experiment" + flags + "--jobs 2 --out " + fresh_dir("exp_jobs"));
  expect_refused(jobs,
                 "curricullm: experiment under mpirun runs one run at a time across the "
                 "job's ranks: --jobs and --launcher do not apply\n");
}

// Data-parallel candidates: with --ranks-per-candidate 2 the two ranks train each of the K = 3
// candidates together (2 shards, one per rank), one candidate after the other; the run directory
// is the one-rank run's with --shards 2, file for file. A one-candidate SAC baseline (K = 1 <
// R = 2) takes both ranks by itself when its shards allow it.
TEST(MpiRun, DataParallelCandidatesGiveTheOneRankRunDirectoryOfTheSameShards) {
  SKIP_WITHOUT_MPI();
  const std::string one = fresh_dir("dp_one"), two = fresh_dir("dp_two");
  CommandResult a = run_curricullm("run" + kSmallRun + "--shards 2 --threads 2 --out " + one);
  ASSERT_EQ(a.code, 0) << a.out;
  CommandResult b =
      mpirun(2, "run" + kSmallRun + "--ranks-per-candidate 2 --threads 1 --out " + two);
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_NE(b.out.find("2 shards each, across 2 ranks (2 per candidate))"), std::string::npos)
      << b.out;
  EXPECT_NE(slurp(two + "/config.json").find("\"shards\": 2,"), std::string::npos);
  const std::vector<std::string> files = learned_files(one);
  EXPECT_EQ(files, learned_files(two));
  EXPECT_GE(files.size(), 20u);
  for (const std::string& f : files)
    EXPECT_TRUE(slurp(one + "/" + f) == slurp(two + "/" + f)) << f << " differs";
  for (const char* c : {"subtask_1/candidate_1", "subtask_1/candidate_3", "subtask_2/candidate_2"})
    EXPECT_EQ(learning_columns(slurp(one + "/" + c + "/train.csv"), 1, 14),
              learning_columns(slurp(two + "/" + c + "/train.csv"), 1, 14))
        << c;
  // Two shards are not one: the plain run learns other numbers.
  const std::string plain = fresh_dir("dp_plain");
  ASSERT_EQ(run_curricullm("run" + kSmallRun + "--threads 2 --out " + plain).code, 0);
  EXPECT_FALSE(slurp(plain + "/subtask_1/candidate_1/policy.ckpt") ==
               slurp(one + "/subtask_1/candidate_1/policy.ckpt"));

  const std::string sac =
      " --env point-reach --method sac --num-envs 4 --final-steps 1200 --eval-episodes 2 "
      "--final-episodes 4 --curve-episodes 2 --seed 2 --shards 2 ";
  const std::string sac_one = fresh_dir("dp_sac_one"), sac_two = fresh_dir("dp_sac_two");
  ASSERT_EQ(run_curricullm("run" + sac + "--threads 1 --out " + sac_one).code, 0);
  CommandResult d = mpirun(2, "run" + sac + "--threads 1 --out " + sac_two);
  ASSERT_EQ(d.code, 0) << d.out;
  EXPECT_NE(d.out.find("across 2 ranks (2 per candidate))"), std::string::npos) << d.out;
  for (const char* f : {"metrics.json", "subtask_1/candidate_1/policy.ckpt", "curve.csv"}) {
    const std::string want = slurp(sac_one + "/" + f);
    ASSERT_FALSE(want.empty()) << f;
    EXPECT_TRUE(want == slurp(sac_two + "/" + f)) << f << " differs";
  }
}

TEST(MpiRun, RanksPerCandidateThatDoNotFitAreRefusedAndIdleRanksAreNamed) {
  SKIP_WITHOUT_MPI();
  CommandResult three =
      mpirun(2, "run" + kSmallRun + "--ranks-per-candidate 3 --out " + fresh_dir("rpc_three"));
  expect_refused(three,
                 "curricullm: --ranks-per-candidate 3 does not divide the job's 2 "
                 "ranks\n");
  CommandResult shards = mpirun(
      2, "run" + kSmallRun + "--shards 1 --ranks-per-candidate 2 --out " + fresh_dir("rpc_shards"));
  expect_refused(shards,
                 "curricullm: --ranks-per-candidate 2 does not divide the run's 1 "
                 "shards (--shards, config.json \"shards\")\n");
  CommandResult split =
      run_curricullm("run" + kSmallRun + "--shards 3 --out " + fresh_dir("rpc_split"));
  EXPECT_EQ(split.code, 2) << split.out;
  EXPECT_EQ(split.out, "curricullm: --num-envs 8 does not split into 3 equal shards (--shards)\n");
  // One candidate and one shard on two ranks: rank 1 idles, and the log says what would use it.
  const std::string human = fresh_dir("rpc_idle");
  CommandResult idle = mpirun(2,
                              "run --env pendulum --method human --num-envs 8 --final-steps 256 "
                              "--eval-episodes 2 --final-episodes 2 --curve-episodes 0 "
                              "--threads 1 --out " +
                                  human);
  ASSERT_EQ(idle.code, 0) << idle.out;
  EXPECT_NE(idle.out.find("1 of 2 ranks idle: more candidates (--samples) or, on a new run, "
                          "--shards P with P ranks per candidate"),
            std::string::npos)
      << idle.out;
  // --resume takes --ranks-per-candidate (placement), and checks it against config.json.
  CommandResult resume = mpirun(2, "run --resume " + human + " --ranks-per-candidate 2");
  expect_refused(resume, "--ranks-per-candidate 2 does not divide the run's 1 shards");
}

// A reward kernel that faults on one rank's envs of a data-parallel learner: both ranks leave
// training with that failure (the same type and message), nobody waits for ever.
TEST(MpiTrain, AFailureOnOneRanksEnvsStopsEveryRankWithIt) {
  SKIP_WITHOUT_MPI();
  const std::string root = geteuid() == 0 ? " --allow-run-as-root" : "";
  CommandResult r = run_command("timeout 120 mpirun --oversubscribe" + root + " -np 2 " +
                                std::string(CURRICULLM_BINARY_DIR) +
                                "/tests/mpi_fault_probe 2>&1; echo \"exit $?\"");
  const std::string fault =
      ": RewardKernelFault: reward kernel of env group 0 stopped with SIGFPE (arithmetic fault, "
      "e.g. integer division by zero) on envs [0, 8)\n";
  EXPECT_NE(r.out.find("rank 0" + fault), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rank 1" + fault), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("exit 0\n"), std::string::npos) << r.out;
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
