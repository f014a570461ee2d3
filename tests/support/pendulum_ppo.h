// Test helper: the PPO pendulum learning check shared by learners_ppo_test (float32) and
// learners_matmul_bf16_test (bf16 products): the recipe, and "the last three updates' mean step
// reward beats the first three's by more than 1". Header-only (gtest assertions).
#pragma once

#include <gtest/gtest.h>

#include <vector>

#include "learners/ppo.h"

namespace curricullm::test_support {

// 64 envs x 50 steps per update, 60 updates (see expect_learned).
constexpr int kPendulumEnvs = 64, kPendulumUpdates = 60;
inline PpoConfig pendulum_ppo_config() {
  PpoConfig cfg;
  cfg.actor_hidden = cfg.critic_hidden = {64, 64};
  cfg.steps_per_env = 50;
  cfg.entropy_coef = 0.0f;
  return cfg;
}

// `step_reward`: the mean step reward of each of the kPendulumUpdates updates.
inline void expect_learned(const std::vector<double>& step_reward) {
  ASSERT_EQ(step_reward.size(), static_cast<size_t>(kPendulumUpdates));
  const size_t n = step_reward.size();
  const double first = (step_reward[0] + step_reward[1] + step_reward[2]) / 3;
  const double last = (step_reward[n - 3] + step_reward[n - 2] + step_reward[n - 1]) / 3;
  EXPECT_GT(last, first + 1.0) << "first " << first << " last " << last;
}

}  // namespace curricullm::test_support
