// Reward-kernel measurements behind `curricullm kernel bench` and `curricullm bench kernel`.
//
// In one run, for one snippet and env, over the same random states (uniform in [-2, 2], fixed
// seed, SoA columns as in the batch):
//   - the JIT kernel (compile_reward, the production path);
//   - the AOT baseline: the same translation unit (kernels/codegen.h) compiled by the system
//     compiler, `g++ -O3 -march=native -ffp-contract=off -fno-math-errno
//     -fno-semantic-interposition -shared -fPIC`, into a shared object loaded with dlopen
//     ($CURRICULLM_AOT_CXX overrides the compiler). Without -fno-semantic-interposition GCC
//     keeps the interposable reward_curriculum out of line under -fPIC, and the baseline becomes
//     a scalar call per env (~100x slower); the JIT would then win for the wrong reason;
//   - optionally PyTorch on the CPU (eager, 1 thread, bench/torch_reward.py run by Debian's
//     python3, $CURRICULLM_PYTHON overrides; only for the Basic Locomotion reward, which the
//     script implements) in two layouts: (N, width) tensors per variable as Isaac Lab reward
//     code has them (torch_envs_per_s) and the SoA rows (torch_soa_envs_per_s, PyTorch's best
//     case); their rewards are checked against the JIT's.
// Throughput: single thread, batches of repeated kernel calls lasting ~0.2 ms (shorter than a
// scheduler time slice, so a loaded machine preempts few of them), JIT and AOT batches
// interleaved (load hits both alike), median time per call -> envs/s; ratio_jit_vs_aot is the
// median over adjacent (JIT, AOT) batch pairs of t_aot / t_jit.
// Compile times: cold = a full compile (worker, clang, optimiser, link, probe) with the cache
// off; warm = a disk-cache hit (memory cache cleared first, as in a new process re-running a
// run); warm_memory = an in-memory hit. Medians of `compile_repeats` runs.
#pragma once

#include <string>
#include <vector>

namespace curricullm {

struct KernelBenchConfig {
  std::string env;
  std::string source;       // the reward snippet
  std::string source_name;  // shown in messages
  std::vector<int> num_envs = {4096};
  bool vs_torch = false;     // also time bench/torch_reward.py (Basic Locomotion only)
  double min_seconds = 0.3;  // per kernel and N
  int compile_repeats = 5;
  uint64_t seed = 1;
};

struct KernelBenchRow {
  int num_envs = 0;
  double jit_envs_per_s = 0, aot_envs_per_s = 0, ratio_jit_vs_aot = 0;
  double max_abs_diff_jit_vs_aot = 0;
  bool has_torch = false;
  double torch_envs_per_s = 0, ratio_jit_vs_torch = 0;          // Isaac Lab layout
  double torch_soa_envs_per_s = 0, ratio_jit_vs_torch_soa = 0;  // SoA rows (PyTorch's best)
  double max_abs_diff_jit_vs_torch = 0;                         // over both layouts
};

struct KernelBenchResult {
  std::string env;
  std::vector<KernelBenchRow> rows;
  double compile_ms_cold = 0, compile_ms_warm = 0, compile_ms_warm_memory = 0;
  double aot_compile_ms = 0;
  std::string aot_command;
  std::string torch_version;  // empty when PyTorch was not run
  std::string torch_error;    // why PyTorch could not run (the rows then have has_torch false)
  // `kernel bench`: the flat object of the first row (env, num_envs, jit_envs_per_s, ...).
  std::string json_single() const;
  // `bench kernel`: {"env", "results": [one object per N], compile times, ...}.
  std::string json_all() const;
  std::string text() const;
};

// Throws std::runtime_error with the compiler's diagnostics if the snippet does not compile
// (JIT or AOT), or naming what failed.
KernelBenchResult run_kernel_bench(const KernelBenchConfig& config);

// The Basic Locomotion reward's snippet (the built-in `humanoid_basic_locomotion`).
std::string basic_locomotion_source();

}  // namespace curricullm
