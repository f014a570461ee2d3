// Training the K candidates of one subtask concurrently: one BatchEnv of K groups x N envs (each
// group its candidate's reward kernel and goal ranges), one learner per group, GroupTrainer
// driving them (learners/group_trainer.h). K candidates cost throughput, not K x wall time.
//
// Seeds: every candidate has its own seed (derive_seed(run seed, purpose, subtask, k)); env j of
// its group draws from Rng(seed, j) and its learner from Rng(seed, kLearnerStreamBase). So a
// candidate's training is a function of (its seed, its reward and goals, the initial policy)
// alone: the same whether it trains with other candidates or alone, for any thread count, and
// whichever other candidates failed.
//
// Fine-tuning: with `init_checkpoint` every learner starts from that learner checkpoint's
// networks, normaliser and optimiser state (Learner::init_from: the previous subtask's chosen
// policy; counters, RNG and replay fresh); without, from scratch.
//
// Data-parallel (inside a ClusterGroupScope of P > 1 ranks, curriculum/scale_out.h): every rank
// of the group calls this with the same candidates; each holds num_envs / P envs of each
// candidate (envs [rank N / P, (rank + 1) N / P) of its batch, on their streams) and shards / P of
// its learner's shards (LearnerSpec's ppo/sac shards), and the candidates train one after the
// other (a data-parallel learner is its batch's only group). The results are those of one rank
// holding all shards (make_learner, when set, is given this rank's envs).
//
// Resume points (mid-training checkpoints, a killed run's way back into a long subtask): with
// CandidateTrainingOptions::resume_every > 0 and a candidate's resume_dir set, every
// resume_every env steps (at the first report at or after each multiple, never at the end) each
// candidate writes resume_<step>.ckpt (its learner's full state: networks, Adam, normaliser,
// RNG, counters, SAC's replay) and then resume_<step>.rows (its train.csv rows, their times and
// its curve points so far) into its resume_dir, and removes its older ones but the one this call
// started from. train_candidates starts from the newest step at which every candidate has both
// files; when a candidate breaks down the others start again from that same point (not from one
// the broken attempt wrote), so that what they learn does not depend on it; all are removed once
// the candidates are saved. A resumed training is not bitwise the uninterrupted one: the
// learners continue exactly, but the envs (whose Bullet worlds and contact caches are not saved)
// begin new episodes, on streams derived from (the candidate's seed, the step); it is a function
// of the resume point, so resuming twice from the same files gives the same result. One rank
// only: a data-parallel candidate (ranks > 1) writes no resume points.
//
// A candidate whose training breaks down (its policy emits NaN/Inf actions, which the batch
// rejects naming the env) is marked failed with the reason; the others are trained again from
// the start without it (their results do not depend on it, see above).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/batch_env.h"
#include "core/env.h"
#include "core/rng.h"
#include "core/thread_pool.h"
#include "curriculum/run_eval.h"
#include "learners/checkpoint.h"
#include "learners/group_trainer.h"
#include "learners/train_run.h"

namespace curricullm {

// Envs per stepping task so that the blocks split evenly over the pool's threads (at most 64
// envs each): threads x ceil(n / (threads x 64)) blocks. Results do not depend on it (BatchEnv).
int balanced_block_size(int num_envs, int threads);

struct TrainCandidate {
  int agent = 0;  // 1-based candidate number k
  RewardKernelFn reward = nullptr;
  GoalRanges goals;  // empty: target ranges
  uint64_t seed = 0;
  std::string checkpoint;  // where the trained learner is saved (policy.ckpt)
  // What `reward` was made from, for another rank to make it again (curriculum/scale_out.h):
  // the snippet the JIT compiled, or the name of a built-in kernel.
  std::string reward_source, builtin_reward;
  std::string resume_dir;  // where its resume points go (see above); "" = none
};

// Learning curves: the target task evaluated during training (run_eval.h's TargetEvaluator, a
// batch of its own, so training is bit for bit the same with or without it). Points are taken at
// the first report at or after each multiple of `every` lineage steps (offset + the candidate's
// own steps), at the start when offset == 0 (the initial policy) and at the end of training.
struct CurveSettings {
  int64_t every = 0;         // lineage env steps between points; 0 = no curve
  int64_t offset = 0;        // lineage env steps before this subtask (the chosen predecessors')
  RolloutSettings rollouts;  // episodes per candidate, horizon, seed (the same for every point)
};

struct CurvePoint {
  int64_t step = 0;  // the candidate's env steps in this subtask
  double success_rate = 0, mean_return = 0, mean_length = 0;
  std::vector<double> metrics;  // EnvSpec::metric_names
};

struct CandidateTrainingOptions {
  LearnerSpec learner;
  int num_envs = 0;             // envs per candidate
  int64_t steps = 0;            // env steps per candidate (rounded, see train_steps_per_candidate)
  std::string init_checkpoint;  // "" = from scratch
  std::string env_task;         // EnvOptions::task the candidates train on ("" = the env's own)
  CurveSettings curve;
  int64_t resume_every = 0;  // env steps per candidate between resume points; 0 = none
  // Builds the learner of candidates[index] over envs [begin, end) (default: PPO or SAC from
  // `learner`, seeded with the candidate's seed). A seam for other learners and for tests.
  std::function<std::unique_ptr<Learner>(int index, int begin, int end, uint64_t seed)>
      make_learner;
};

// Steps actually taken per candidate: PPO rounds up to whole rollouts (num_envs x steps_per_env).
int64_t train_steps_per_candidate(const CandidateTrainingOptions& options);
// The env steps at which the candidate directory `dir` holds a whole resume point (both files),
// unsorted; none when it holds none or does not exist.
std::vector<int64_t> resume_steps(const std::string& dir);

struct CandidateOutcome {
  int agent = 0;
  bool ok = false;
  std::string failure;              // when !ok
  std::vector<GroupMetrics> rows;   // one per report (train.csv), when ok
  std::vector<double> row_times;    // unix wall time of each row
  std::vector<std::string> losses;  // the learner's loss names
  int64_t env_steps = 0;
  std::vector<CurvePoint> curve;  // when options.curve.every > 0
};

struct CandidateTraining {
  std::vector<CandidateOutcome> outcomes;  // in the order given
  double setup_s = 0;                      // building batches and learners, loading the init
  double train_s = 0;                      // GroupTrainer::train wall time
  double save_s = 0;                       // checkpoints
  double curve_s = 0;                      // learning-curve evaluations (inside train_s)
  TimeSplit time;                          // the trainer's split of train_s
  int attempts = 1;                        // > 1 when a candidate broke down and was removed
  int64_t resumed_from = 0;                // env steps per candidate of the resume point used
};

// Live reports (`index` into `candidates`). `on_restart` is called when a broken-down candidate
// was removed and the others start again (discard what on_report saw).
struct TrainingCallbacks {
  std::function<void(int index, const GroupMetrics& metrics)> on_report;
  std::function<void()> on_restart;
  // Training continues from a resume point: `restored` holds the candidate's rows and curve so
  // far (called for every candidate, before any new report).
  std::function<void(int index, const CandidateOutcome& restored)> on_resume;
};

// Trains, then saves every ok candidate's learner to its `checkpoint`. Throws what the learners
// or the batch throw for other reasons (e.g. an unreadable init checkpoint).
CandidateTraining train_candidates(const EnvSpec& spec, ThreadPool& pool,
                                   const std::vector<TrainCandidate>& candidates,
                                   const CandidateTrainingOptions& options,
                                   const TrainingCallbacks& callbacks = {});

// A candidate's outcome as checkpoint fields under `prefix` (agent, ok, failure, losses,
// env_steps, rows, row_times, curve): what a resume point keeps beside its learner, and what
// crosses ranks (curriculum/scale_out.h). Loading fails naming the field that is malformed.
void candidate_outcome_fields(CheckpointFields& f, const std::string& prefix, const EnvSpec& spec,
                              CandidateOutcome& o);

// train.csv is learners/train_run.h's train_csv_header / train_csv_row; curve.csv's numbers are
// written the same way (format_g6).

// A candidate's train.csv: the header of its losses, then its rows with their times.
std::string train_csv_text(const EnvSpec& spec, const CandidateOutcome& o);

// curve.csv of one candidate: lineage_step, step, success_rate, mean_return, episode_length and
// the env's metrics, one row per point (lineage_step = offset + step).
std::string curve_csv_header(const EnvSpec& spec);
std::string curve_csv_row(const CurvePoint& p, int64_t offset);

// A numeric CSV file (train.csv): header names and rows of numbers. Throws std::runtime_error
// naming `where` and the line for a malformed row.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  int column(const std::string& name) const;  // -1 when absent
};
CsvTable parse_csv(const std::string& text, const std::string& where);

}  // namespace curricullm
