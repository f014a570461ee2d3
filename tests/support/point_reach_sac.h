// Test helper: HER SAC on point-reach (robotics preset, normaliser on, 8 envs, 120 batch steps)
// and all of the learner's numbers afterwards (actor, critics, target critics, entropy
// coefficient), for bitwise comparisons across thread counts, shards and bf16 products. Used by
// learners_sac_test and learners_matmul_bf16_test. Header-only (gtest assertions).
#pragma once

#include <gtest/gtest.h>

#include <vector>

#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "learners/sac.h"
#include "robots/registry.h"

namespace curricullm::test_support {

inline std::vector<float> point_reach_sac(int shards, int threads, bool bf16 = false) {
  ThreadPool pool(threads);
  BatchEnv batch(make_env("point-reach", 8), pool, BatchConfig{3, 4});
  batch.set_reward(builtin_reward_kernel("point_reach_sparse").fn());
  SacConfig c = SacConfig::robotics();
  c.learning_starts = 64;
  c.her = true;
  c.shards = shards;
  c.bf16 = bf16;
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kSac, {}, c}, 5));
  trainer.train(8 * 120);
  const auto& sac = static_cast<const SacLearner&>(trainer.learner(0));
  EXPECT_GT(sac.gradient_steps(), 100);
  std::vector<float> all(sac.actor_params().begin(), sac.actor_params().end());
  all.insert(all.end(), sac.critic_params().begin(), sac.critic_params().end());
  all.insert(all.end(), sac.target_params().begin(), sac.target_params().end());
  all.push_back(sac.ent_coef());
  return all;
}

}  // namespace curricullm::test_support
