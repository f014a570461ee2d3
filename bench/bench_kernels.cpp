// Google Benchmark suite for reward kernels: the JIT kernel against its AOT twin (the built-in,
// compiled by the project's compiler with the same floating-point flags) for the Basic
// Locomotion reward (humanoid-velocity, arithmetic only) and the ant human reward (expf ->
// libmvec), N in {4096, 65536}, one thread; and the JIT compile times (cold, disk-cache hit,
// memory-cache hit). items_per_second = envs per second.
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/columns.h"
#include "core/rng.h"
#include "jit/compile.h"
#include "kernels/builtin_kernels.h"
#include "robots/registry.h"

namespace {

using namespace curricullm;

ColumnStore random_states(const Schema& schema, int n) {
  ColumnStore cols(schema.num_columns(), n);
  Rng rng(1, 0);
  for (int c = 0; c < schema.num_columns(); ++c)
    for (int i = 0; i < n; ++i) cols.at(c, i) = rng.uniform(-2.0f, 2.0f);
  return cols;
}

const BuiltinKernel& builtin(const char* name) {
  const BuiltinKernel* k = find_builtin_kernel(name);
  if (!k) throw std::logic_error(std::string("no built-in reward ") + name);
  return *k;
}

RewardKernel jit_kernel(const BuiltinKernel& k) {
  CompileOptions o;
  o.use_cache = false;
  CompileResult r = compile_reward(find_env_spec(std::string(k.env)).schema, k.source, o);
  if (!r.ok) throw std::runtime_error(r.diagnostics);
  return r.kernel;
}

void run_kernel(benchmark::State& state, const BuiltinKernel& k, RewardKernelFn fn) {
  int n = static_cast<int>(state.range(0));
  ColumnStore cols = random_states(find_env_spec(std::string(k.env)).schema, n);
  std::vector<float> reward(n);
  for (auto _ : state) {
    fn(cols.column_pointers(), 0, n, reward.data());
    benchmark::DoNotOptimize(reward.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * n);
}

void BM_BasicLocomotionJit(benchmark::State& state) {
  const BuiltinKernel& k = builtin("humanoid_basic_locomotion");
  RewardKernel kernel = jit_kernel(k);
  run_kernel(state, k, kernel.fn());
}
void BM_BasicLocomotionAot(benchmark::State& state) {
  const BuiltinKernel& k = builtin("humanoid_basic_locomotion");
  run_kernel(state, k, k.fn);
}
void BM_AntHumanJit(benchmark::State& state) {
  const BuiltinKernel& k = builtin("ant_human");
  RewardKernel kernel = jit_kernel(k);
  run_kernel(state, k, kernel.fn());
}
void BM_AntHumanAot(benchmark::State& state) {
  const BuiltinKernel& k = builtin("ant_human");
  run_kernel(state, k, k.fn);
}

void BM_CompileCold(benchmark::State& state) {
  const BuiltinKernel& k = builtin("humanoid_basic_locomotion");
  const Schema& schema = find_env_spec(std::string(k.env)).schema;
  CompileOptions o;
  o.use_cache = false;
  for (auto _ : state) benchmark::DoNotOptimize(compile_reward(schema, k.source, o).ok);
}

void BM_CompileWarm(benchmark::State& state) {
  bool disk = state.range(0) == 1;  // 1: disk hit (memory cache cleared), 0: memory hit
  const BuiltinKernel& k = builtin("humanoid_basic_locomotion");
  const Schema& schema = find_env_spec(std::string(k.env)).schema;
  CompileOptions o;
  o.cache_dir = "/tmp/curricullm_bench_kernels_cache_" + std::to_string(getpid());
  clear_compile_memory_cache();
  if (!compile_reward(schema, k.source, o).ok) {  // fills the caches the loop times
    state.SkipWithError("humanoid_basic_locomotion does not compile");
    return;
  }
  for (auto _ : state) {
    if (disk) clear_compile_memory_cache();
    benchmark::DoNotOptimize(compile_reward(schema, k.source, o).cache_hit);
  }
  std::filesystem::remove_all(o.cache_dir);
}

BENCHMARK(BM_BasicLocomotionJit)->Arg(4096)->Arg(65536);
BENCHMARK(BM_BasicLocomotionAot)->Arg(4096)->Arg(65536);
BENCHMARK(BM_AntHumanJit)->Arg(4096)->Arg(65536);
BENCHMARK(BM_AntHumanAot)->Arg(4096)->Arg(65536);
BENCHMARK(BM_CompileCold)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CompileWarm)
    ->ArgName("disk")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
