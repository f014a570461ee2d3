// `mpirun -np R curricullm bench scale`: what R ranks x 1 thread give against 1 rank x R
// threads on the same work, for both kinds of scale-out (DESIGN.md, core/cluster.h):
//
//   data-parallel: one PPO learner over N envs (the human reward of the env) with S = R shards.
//     Baseline: rank 0 alone, R threads, all N envs and all S shards in one process. Scaled:
//     every rank 1 thread, N / R envs, S / R shards; gradients allreduced per minibatch.
//     data_parallel_ratio = baseline seconds / scaled seconds (same env steps, same bits).
//   candidates: K = R PPO candidates of n envs each. Baseline: rank 0 alone, one batch of K
//     groups (the loop's train_candidates layout), R threads. Scaled: each rank one candidate,
//     1 thread. candidates_ratio = baseline seconds / scaled seconds.
//
// Only GroupTrainer::train is timed; the two layouts alternate `repeats` times and the medians
// are compared; a scaled time is the slowest rank's. While rank 0 runs a baseline the other
// ranks wait in core/cluster.h's idle_barrier (sleeping, not spinning).
//
// Communication, counted by core/cluster.h during the scaled data-parallel timing (per rank):
// collectives and bytes per PPO iteration (rollout + update) and, from the learner's shape,
// the analytic split (gradient allreduces, loss/normaliser/advantage gathers, the report's
// episode sums, the per-step failure agreements: one 8-byte allreduce per batch step, see
// learners/group_trainer.h). A model then predicts throughput at 8, 64 and 512 ranks on 10 GbE and
// on InfiniBand from the measured per-rank compute time (weak scaling: N / R envs per rank as
// measured), with the latency/bandwidth figures and collective algorithms stated in the JSON
// and the README. The candidates mode moves checkpoints only (one broadcast of the initial
// policy, K gathered ones per subtask): its bytes per subtask are reported from the checkpoint
// size.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace curricullm {

struct ScaleBenchConfig {
  std::string env = "ant";
  int num_envs = 256;  // data-parallel: all ranks' envs; candidates: envs per candidate
  int iterations = 3;  // PPO iterations (rollout + update) per timing
  int repeats = 3;
  uint64_t seed = 1;
};

struct ScaleModelRow {
  std::string network;
  int ranks = 0;
  double seconds_per_iteration = 0, comm_seconds = 0, env_steps_per_s = 0, efficiency = 0;
};

struct ScaleBenchResult {
  std::string env;
  int ranks = 0, num_envs = 0, iterations = 0, steps_per_env = 0;
  double dp_one_rank_s = 0, dp_ranks_s = 0, data_parallel_ratio = 0;
  double candidates_one_rank_s = 0, candidates_ranks_s = 0, candidates_ratio = 0;
  double dp_steps_per_s = 0, candidates_steps_per_s = 0;  // scaled, all ranks
  // data-parallel communication per rank per PPO iteration: measured, and the analytic split
  int64_t collectives_per_iteration = 0, bytes_per_iteration = 0;
  int64_t params = 0, gradient_allreduces = 0, gradient_bytes = 0;
  int64_t gathers = 0, gather_bytes = 0;
  int64_t step_agreements = 0;  // one 8-byte allreduce per batch step
  int64_t checkpoint_bytes = 0, candidates_bytes_per_subtask = 0;
  double compute_s_per_iteration = 0;  // scaled data-parallel time per iteration (one rank)
  std::vector<ScaleModelRow> model;
  std::string json() const;
  std::string text() const;
};

// Throws std::invalid_argument for a bad configuration or fewer than 2 ranks.
void check_scale_bench(const ScaleBenchConfig& config);
ScaleBenchResult run_scale_bench(const ScaleBenchConfig& config);

}  // namespace curricullm
