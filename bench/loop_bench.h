// The CurricuLLM loop's two cost targets, behind `curricullm bench loop`:
//
// (a) K candidates in parallel: K groups x N envs in one batch, each group its own PPO learner
//     (the loop's training), against ONE candidate with the same total env count (one group of
//     K x N envs, one learner) for the same number of batch steps, i.e. the same env steps.
//     Only GroupTrainer::train is timed (batch and learners are built outside the clock); the
//     two are timed alternately `repeats` times and the medians compared. Target: ratio
//     k_over_one <= 1.2.
// (b) Loop overhead: a small but complete `curricullm run` (builtin designer, K candidates, the
//     env's builtin curriculum) in a temporary directory with a fresh JIT cache (every reward
//     compiles cold, as in a run with new LLM code). overhead_share = (wall - LLM calls -
//     training) / (wall - LLM calls): prompts, parsing, compiling, evaluation rollouts, building
//     batches and learners, checkpoints, run-directory files, TensorBoard file and report.
//     Target: <= 0.05. loop_overhead_share counts only the loop's own work (prompts, parsing,
//     compiling, evaluation rollouts): (prompt_parse + compile + eval) / (wall - LLM calls).
//     The run's budgets are the defaults scaled down at the defaults'
//     evaluation-to-training ratio (eval_episodes x eval_horizon / steps_per_subtask =
//     16 x 1000 / 1M = 1.6 %).
#pragma once

#include <cstdint>
#include <string>

namespace curricullm {

struct LoopBenchConfig {
  std::string env = "ant";
  int samples = 3;    // K
  int num_envs = 64;  // envs per candidate
  int threads = 0;    // 0: all cores
  uint64_t seed = 1;
  // (a)
  int iterations = 6;  // PPO rollouts per timing
  int repeats = 3;     // alternating timings per case (medians compared)
  // (b)
  bool run = true;
  int64_t steps_per_subtask = 49152;  // per candidate (32 PPO rollouts of 64 envs x 24 steps)
  int64_t final_steps = 98304;        // scripts/demo's budgets
  int eval_episodes = 8;
  int eval_horizon = 100;
  int final_episodes = 16;
};

struct LoopBenchResult {
  std::string env;
  int samples = 0, num_envs = 0, threads = 0;
  // (a)
  int64_t batch_steps = 0;
  double k_parallel_s = 0, one_candidate_s = 0, k_over_one = 0;
  double k_parallel_steps_per_s = 0, one_candidate_steps_per_s = 0;
  // (b)
  bool has_run = false;
  int subtasks = 0;
  double run_s = 0, llm_s = 0, train_s = 0, prompt_parse_s = 0, compile_s = 0, train_setup_s = 0,
         eval_s = 0, other_s = 0, overhead_share = 0, loop_overhead_share = 0;
  int64_t train_env_steps = 0;
  std::string json() const;
  std::string text() const;
};

LoopBenchResult run_loop_bench(const LoopBenchConfig& config);

}  // namespace curricullm
