// Google Benchmark suite: Ant env stepping at N in {1, 64, 1024, 4096} x threads {1, 2}, with the
// raw sequential Bullet loop at the same N as the baseline (report: items_per_second = env steps).
// BM_AntJointRows is the A/B of the joint rows (robots/bullet_world.h): one ant under random
// torques with one-body rows (0), Bullet's own two-sided rows (1; the same motion) and, in a
// build on the armature-patched Bullet, no drive rows (2: the armature in the joint inertia).
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "core/batch_env.h"
#include "kernels/reward_kernel.h"
#include "robots/ant_body.h"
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

void BM_AntJointRows(benchmark::State& state) {
  const JointRows rows = static_cast<JointRows>(state.range(0));
  BulletWorld world(kAntErp);
  world.add_static(&shared_floor_shape(), btTransform::getIdentity(), 1);
  AntBody ant(world, rows);
  Rng resets(1, 0);
  ant.reset(resets, 0, 0, 0.1f);
  std::vector<float> actions = random_actions(4096, kAntJoints, 3);
  size_t next = 0;
  for (auto _ : state) {
    ant.step(actions.data() + next * kAntJoints);
    next = (next + 1) % 4096;
    AntState s = ant.read();
    if (s.position.z() < kAntHealthyZMin || s.projected_gravity.z() > 0)
      ant.reset(resets, 0, 0, 0.1f);
  }
  state.SetItemsProcessed(state.iterations());
  const char* labels[] = {"one-body rows", "Bullet's two-body rows", "armature, no drive rows"};
  state.SetLabel(labels[state.range(0)]);
}

BENCHMARK(BM_AntJointRows)
    ->DenseRange(0, kBulletHasArmature ? 2 : 1)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_AntBatch)
    ->ArgsProduct({{1, 64, 1024, 4096}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_AntRawLoop)->Arg(1)->Arg(64)->Arg(1024)->Arg(4096)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
