// `bench env`'s raw baseline loop steps the batch's worlds: the baseline's workload (and, under
// --policy, the states whose actions it replays) is the batch's.
#include <gtest/gtest.h>

#include <vector>

#include "bench/env_bench.h"
#include "core/batch_env.h"
#include "kernels/reward_kernel.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

// From the same seeds and with the same actions, the raw loop's observations equal the batch's
// bit for bit, through terminations and the 1000-step timeout.
TEST(RawEnvLoop, StepsTheBatchsStatesThroughResets) {
  EnvBenchConfig c;
  c.env = "ant";
  c.num_envs = 8;
  c.seed = 3;
  RawEnvLoop raw(c);
  ThreadPool pool(2);
  BatchEnv batch(make_env(c.env, c.num_envs), pool, BatchConfig{c.seed, 4});
  batch.set_reward(builtin_reward_kernel(batch.spec().human_reward).fn());
  batch.reset();
  const int a_dim = batch.spec().action_dim, o_dim = batch.spec().obs_dim();
  Rng rng(1, 2);
  std::vector<float> actions(static_cast<size_t>(c.num_envs) * a_dim);
  for (int s = 0; s < 1010; ++s) {
    for (float& a : actions) a = 1.5f * rng.normal();
    batch.step(actions);
    raw.step(actions);
  }
  EXPECT_GE(batch.episodes_finished(), c.num_envs);  // every env was reset at least once
  std::vector<float> obs(o_dim);
  for (int i = 0; i < c.num_envs; ++i) {
    raw.write_obs(i, obs.data());
    for (int k = 0; k < o_dim; ++k)
      ASSERT_EQ(obs[k], batch.obs()[static_cast<size_t>(i) * o_dim + k])
          << "env " << i << " obs " << k;
  }
}

}  // namespace
}  // namespace curricullm
