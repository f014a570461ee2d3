// Learner measurements behind `curricullm bench learner` and the Google Benchmark suite.
//
// PPO: one full update (epochs x minibatches over a synthetic rollout of N envs x T steps, the
// humanoid shapes obs 45 / actions 12 / [128, 128, 128] by default) on the thread pool;
// throughput in samples/s (minibatch samples x passes) and GFLOP/s (the FLOPs the update
// executes: GEMMs, elementwise work, reductions, Adam). Baseline in the same run: the very GEMMs
// of that update (each layer's forward, dW and dX product at the minibatch's width) as plain
// Eigen sgemm, on 1 thread and on all threads (T independent column slices at once).
// ratio_vs_gemm = update GFLOP/s / sgemm GFLOP/s at the update's thread count; the sgemm peak is
// the better of the full-width products and the chunk-width products the update really runs,
// timed in blocks as long as one update (a loaded machine slows both alike). The *_per_cpu_s
// numbers divide by process CPU time instead of wall time.
// With bf16: the same PPO updates or SAC gradient steps again with bfloat16 products (AMX or
// AVX512-BF16, named by bf16_kernel)
// (PpoConfig::bf16, SacConfig::bf16): bf16_samples_per_s and bf16_speedup over float32.
// SAC: gradient steps on a filled replay (single-threaded, as SAC runs), the same baseline at the
// batch size, and the Pendulum-v1 solve measured like RLtools: evaluate every 1000 env steps
// (10 episodes, deterministic policy, evaluation inside the wall clock); pendulum_solve_s and
// pendulum_solve_steps are the wall time and env step of the first evaluation with mean
// return >= -200 (-1 if not solved within max_steps).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "learners/pendulum_solve.h"
#include "learners/sac.h"

namespace curricullm {

struct LearnerBenchConfig {
  Algo algo = Algo::kPpo;
  std::string preset = "pendulum";  // SAC preset (sb3 | pendulum)
  int threads = 0;                  // 0: all cores
  int num_envs = 4096;              // PPO rollout envs
  int steps_per_env = 24;           // PPO rollout length
  int repeats = 2;                  // timed updates (PPO) after one warm-up
  int sac_gradient_steps = 1000;    // timed SAC gradient steps
  int64_t max_solve_steps = 30000;  // SAC pendulum budget
  uint64_t seed = 1;
  bool solve = true;    // SAC: also run the pendulum solve ...
  int solve_seeds = 5;  // ... with seeds seed .. seed + solve_seeds - 1 (medians reported)
  bool bf16 = false;    // also time the update with bf16 products (PpoConfig/SacConfig::bf16)
};

struct LearnerBenchResult {
  Algo algo = Algo::kPpo;
  std::string preset;
  int threads = 0, update_threads = 0, batch = 0;
  double samples_per_s = 0, gflops = 0;
  double gemm_1thread_gflops = 0, gemm_all_threads_gflops = 0, gemm_peak_gflops = 0;
  double ratio_vs_gemm = 0;
  // The same per busy CPU second (process CPU time): what the ratio is without other load.
  double gflops_per_cpu_s = 0, gemm_gflops_per_cpu_s = 0, ratio_vs_gemm_cpu = 0;
  // With bf16: the same updates with bf16 products; speedup = float32 wall / bf16 wall.
  bool has_bf16 = false;
  double bf16_samples_per_s = 0, bf16_speedup = 0;
  std::string bf16_kernel;  // "amx" or "avx512-bf16" (matmul_bf16.h)
  bool has_solve = false;
  double pendulum_solve_s = -1;
  int64_t pendulum_solve_steps = -1;
  double pendulum_final_return = 0;
  int pendulum_solve_seeds = 0, pendulum_solved_seeds = 0;
  double pendulum_solve_cpu_s = -1;  // process CPU seconds of the median run
  std::string json() const;
  std::string text() const;
};

// std::invalid_argument naming the flag for a configuration run_learner_bench refuses.
void check_learner_bench(const LearnerBenchConfig& config);
LearnerBenchResult run_learner_bench(const LearnerBenchConfig& config);

}  // namespace curricullm
