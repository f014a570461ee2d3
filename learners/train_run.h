// One training run of one task code (the `curricullm train` verb, no LLM): a BatchEnv with one
// env group, its reward kernel and goal ranges, one learner, driven by GroupTrainer (K = 1).
//
// Writes into out_dir:
//   train.csv    one row per report: step, mean_return, episode_length, success_rate, episodes,
//                the env's metrics, the learner's losses, steps_per_s and the wall-time split
//                time_physics_s, time_reward_s, time_env_other_s, time_inference_s,
//                time_update_s (seconds spent in that stage since the previous row), wall_time
//                (unix seconds); the run directory's train.csv (curriculum/loop_train.h) is the
//                same file, written by the same train_csv_header / train_csv_row
//   ckpt_<step>.ckpt  periodic full learner checkpoints (the newest one is kept)
//   policy.ckpt  the final full learner checkpoint (written atomically, core/io.h)
//   latest       symlink to the newest checkpoint (policy.ckpt at the end): what a resume reads
// PPO runs are rounded up to whole iterations (N envs x steps_per_env steps each).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/env.h"
#include "core/goal_ranges.h"
#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"

namespace curricullm {

// The names above, for run_training and for what `curricullm train` refuses or removes in --out.
inline constexpr const char* kTrainCsvFile = "train.csv";
inline constexpr const char* kFinalCheckpointFile = "policy.ckpt";
inline constexpr const char* kLatestLink = "latest";
std::string periodic_checkpoint_name(int64_t env_steps);  // "ckpt_<env_steps>.ckpt"
// The step of a periodic checkpoint's file name; nullopt for any other name.
std::optional<int64_t> periodic_checkpoint_step(const std::string& name);

struct TrainOptions {
  std::string env;
  std::string env_task;  // EnvOptions::task ("" = the env's own; --human: EnvSpec::human_task)
  RewardKernel reward;   // the task's reward (built-in or JIT); required
  GoalRanges goals;      // empty: the env's target ranges
  LearnerSpec learner;   // algorithm and its configuration (HER: learner.sac.her)
  std::string init_checkpoint;  // fine-tune from this learner checkpoint ("" = fresh)
  int64_t steps = 0;            // env steps over all envs
  int num_envs = 0;             // 0: 64 for PPO, 1 for SAC
  uint64_t seed = 0;
  int threads = 0;  // 0: all cores
  int shards = 0;   // data-parallel shards (learners/ppo.h, sac.h); 0: the job's rank count
  std::string out_dir;
  int checkpoint_every = 0;  // reports between periodic checkpoints (0: about 10 per run)
  bool progress = false;     // rewrite a progress line on stderr
  // Resume (`train --resume`): continue from this periodic checkpoint of out_dir, taken at
  // resume_step env steps; train.csv keeps its rows up to that step. The learner continues
  // exactly (Learner::load); the envs start new episodes on streams of (seed, resume_step), since
  // their Bullet worlds are not saved: not bitwise the uninterrupted run, but a function of the
  // checkpoint (the same for any thread count).
  std::string resume_checkpoint;
  int64_t resume_step = 0;
  // Called on rank 0 once the learner is built (and its --init or resume checkpoint loaded),
  // before out_dir is written: a caller writes its inputs there only when the training can start.
  std::function<void()> on_ready;
  // Test hook: raise SIGKILL in this report (1-based, counted from the run's start), after its
  // train.csv row and before its checkpoint (0 = never).
  int64_t kill_at_report = 0;
};

// train.csv, the one format of every training run (`train`, and every candidate of `run`):
// numbers as %.6g (format_g6: a value read back and printed again is unchanged), wall_time as
// unix seconds with 3 decimals.
std::string train_csv_header(const EnvSpec& spec, const std::vector<std::string>& loss_names);
std::string train_csv_row(const GroupMetrics& m, double wall_time);

struct TrainSummary {
  int64_t env_steps = 0;     // the learner's, a resumed training's earlier steps included
  int64_t resumed_from = 0;  // env steps before this process (TrainOptions::resume_step)
  double wall_s = 0;
  int64_t reports = 0;
  GroupMetrics last;  // the last report
  TimeSplit time;     // whole run
  std::string checkpoint;
};

// Under `mpirun -np R` (core/cluster.h) a PPO training is data-parallel: rank r steps envs
// [r N / R, (r + 1) N / R) (their own env streams) and holds shards [r S / R, (r + 1) S / R)
// of the learner (PPO: learners/ppo.h, SAC: sac.h), S = TrainOptions::shards or R (the split
// is learners/learner.h's rank_share). Only rank 0 writes files. The learning is a function of S
// alone: R ranks give bitwise the checkpoint that one rank gives with `--shards S` (train.csv's
// episode columns can differ in the last digit: the ranks' episode sums are added in another
// order).
TrainSummary run_training(const TrainOptions& options);

}  // namespace curricullm
