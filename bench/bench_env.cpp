// Google Benchmark suite: Ant env stepping at N in {1, 64, 1024, 4096} x threads {1, 2}, with the
// raw sequential Bullet loop at the same N as the baseline (report: items_per_second = env steps).
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "core/batch_env.h"
#include "kernels/reward_kernel.h"
#include "robots/registry.h"

namespace {

using namespace curricullm;

std::vector<float> random_actions(int n, int a, uint64_t seed) {
  Rng rng(seed, 7);
  std::vector<float> v(static_cast<size_t>(n) * a);
  for (float& x : v) x = rng.uniform(-1, 1);
  return v;
}

void BM_AntBatch(benchmark::State& state) {
  int n = static_cast<int>(state.range(0)), threads = static_cast<int>(state.range(1));
  ThreadPool pool(threads);
  BatchEnv batch(make_env("ant", n), pool, BatchConfig{1, 64});
  batch.set_reward(builtin_reward_kernel("ant_human").fn());
  batch.reset();
  std::vector<float> actions = random_actions(n, batch.action_dim(), 1);
  for (auto _ : state) batch.step(actions);
  state.SetItemsProcessed(state.iterations() * n);
}

void BM_AntRawLoop(benchmark::State& state) {
  int n = static_cast<int>(state.range(0));
  std::unique_ptr<EnvInstances> envs = make_env("ant", n);
  GoalRanges goals = envs->spec().target_ranges();
  std::vector<Rng> rngs;
  for (int i = 0; i < n; ++i) rngs.emplace_back(1, i), envs->reset(i, rngs.back(), goals);
  std::vector<float> actions = random_actions(n, envs->spec().action_dim, 1);
  for (auto _ : state)
    for (int i = 0; i < n; ++i) envs->step(i, actions.data() + i * 8, rngs[i], goals);
  state.SetItemsProcessed(state.iterations() * n);
}

BENCHMARK(BM_AntBatch)
    ->ArgsProduct({{1, 64, 1024, 4096}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_AntRawLoop)->Arg(1)->Arg(64)->Arg(1024)->Arg(4096)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
