// Zero heap allocations per training iteration after warm-up: every malloc-family call of the
// process is counted (this binary interposes malloc/calloc/realloc/memalign/posix_memalign/
// aligned_alloc over glibc's) while the learners act, observe and update. Eigen, TBB and the
// standard library all allocate through these. The batch's own step is not the learners' and
// is not counted.
#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <vector>

#include "kernels/reward_kernel.h"
#include "learners/ppo.h"
#include "learners/sac.h"
#include "robots/registry.h"

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);
}

namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
void note() {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
}
}  // namespace

extern "C" {
void* malloc(size_t n) {
  note();
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) {
  note();
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  note();
  return __libc_realloc(p, n);
}
void free(void* p) {
  __libc_free(p);
}
void* memalign(size_t a, size_t n) {
  note();
  return __libc_memalign(a, n);
}
void* aligned_alloc(size_t a, size_t n) {
  note();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, size_t a, size_t n) {
  note();
  void* p = __libc_memalign(a, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}

namespace curricullm {
namespace {

long learner_allocations(Learner& l, BatchEnv& batch, int warmup_steps, int steps) {
  std::vector<float> actions(static_cast<size_t>(batch.num_envs()) * batch.action_dim(), 0.0f);
  batch.reset();
  auto one = [&](bool count) {
    counting = count;
    l.act(batch, actions.data());
    counting = false;
    batch.step(actions);
    counting = count;
    l.observe(batch);
    if (l.update_due()) l.update();
    counting = false;
  };
  for (int s = 0; s < warmup_steps; ++s) one(false);
  allocations = 0;
  int64_t updates = l.updates();
  for (int s = 0; s < steps; ++s) one(true);
  EXPECT_GT(l.updates(), updates) << "no update happened in the counted steps";
  return allocations.load();
}

TEST(Allocations, CounterSeesAllocations) {
  allocations = 0;
  counting = true;
  std::vector<int>* v = new std::vector<int>(100);
  counting = false;
  delete v;
  EXPECT_GE(allocations.load(), 2);
}

TEST(Allocations, PpoIterationAllocatesNothingAfterWarmUp) {
  ThreadPool pool(2);
  BatchEnv batch(make_env("pendulum", 256), pool, BatchConfig{1, 64});
  batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
  PpoConfig c;  // humanoid recipe sizes ([128, 128, 128]), chunks of 512 over 8 slices
  c.steps_per_env = 8;
  PpoLearner ppo(batch.spec(), 0, 256, c, 1, 0, pool);
  EXPECT_EQ(learner_allocations(ppo, batch, 16, 16), 0);
}

// The sharded learner (data-parallel layout in one process) too: its per-shard moments, loss
// sums and fixed-point gradient live in buffers sized at construction.
TEST(Allocations, ShardedPpoIterationAllocatesNothingAfterWarmUp) {
  ThreadPool pool(2);
  BatchEnv batch(make_env("pendulum", 256), pool, BatchConfig{1, 64});
  batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
  PpoConfig c;
  c.steps_per_env = 8;
  c.shards = 4;
  PpoLearner ppo(batch.spec(), 0, 256, c, 1, 0, pool);
  EXPECT_EQ(learner_allocations(ppo, batch, 16, 16), 0);
}

TEST(Allocations, SacGradientStepsAllocateNothingAfterWarmUp) {
  for (int threads : {1, 2}) {  // 2: the critics' passes as two pool tasks
    ThreadPool pool(threads);
    BatchEnv batch(make_env("point-reach", 4), pool, BatchConfig{1, 64});
    batch.set_reward(builtin_reward_kernel("point_reach_sparse").fn());
    SacConfig c = SacConfig::sb3();  // [256, 256], batch 256
    c.her = true;
    c.learning_starts = 200;
    SacLearner sac(batch.spec(), 0, 4, c, 1, 0, &pool);
    EXPECT_EQ(learner_allocations(sac, batch, 120, 20), 0) << threads << " thread(s)";
  }
}

// The sharded SAC learner (two shards of 2 envs, HER) as well.
TEST(Allocations, ShardedSacGradientStepsAllocateNothingAfterWarmUp) {
  ThreadPool pool(2);
  BatchEnv batch(make_env("point-reach", 4), pool, BatchConfig{1, 64});
  batch.set_reward(builtin_reward_kernel("point_reach_sparse").fn());
  SacConfig c = SacConfig::sb3();
  c.her = true;
  c.learning_starts = 200;
  c.shards = 2;
  SacLearner sac(batch.spec(), 0, 4, c, 1, 0, &pool);
  EXPECT_EQ(learner_allocations(sac, batch, 120, 20), 0);
}

}  // namespace
}  // namespace curricullm
