// The tiny learner-test envs: `pendulum` (Gymnasium Pendulum-v1) and `point-reach` (2-D point
// mass, sparse goal reward, HER goal variables).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/batch_env.h"
#include "kernels/reward_kernel.h"
#include "robots/pendulum.h"
#include "robots/point_reach.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

TEST(Pendulum, StepMatchesGymnasiumDynamicsAndReward) {
  ThreadPool pool(1);
  BatchEnv batch(make_env("pendulum", 1), pool, BatchConfig{1, 64});
  batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
  batch.reset();
  auto& env = static_cast<PendulumEnv&>(batch.instances());
  env.set_state(0, 3.0, 7.5);
  std::vector<float> action = {0.5f};  // torque 1
  batch.step(action);
  // Gymnasium: thdot' = 7.5 + (15 sin 3 + 3 * 1) * 0.05, clipped to 8; th' = 3 + thdot' * 0.05.
  double thdot = std::min(8.0, 7.5 + (15 * std::sin(3.0) + 3.0) * 0.05);
  EXPECT_NEAR(env.theta_dot(0), thdot, 1e-12);
  EXPECT_NEAR(env.theta(0), 3.0 + thdot * 0.05, 1e-12);
  EXPECT_NEAR(batch.obs()[0], std::cos(3.0 + thdot * 0.05), 1e-6);
  EXPECT_NEAR(batch.obs()[1], std::sin(3.0 + thdot * 0.05), 1e-6);
  EXPECT_NEAR(batch.obs()[2], thdot, 1e-6);
  // Reward on the pre-step state: -(3^2 + 0.1 * 7.5^2 + 0.001 * 1^2).
  EXPECT_NEAR(batch.reward()[0], -(9.0 + 0.1 * 56.25 + 0.001), 1e-4);
}

TEST(Pendulum, AngleIsNormalisedAndSpeedClipped) {
  ThreadPool pool(1);
  BatchEnv batch(make_env("pendulum", 1), pool, BatchConfig{1, 64});
  batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
  batch.reset();
  auto& env = static_cast<PendulumEnv&>(batch.instances());
  env.set_state(0, 2 * M_PI + 0.5, 9.0);  // theta wraps to 0.5
  batch.step(std::vector<float>{-1.0f});
  int theta = pendulum_spec().schema.column_of("theta");
  EXPECT_NEAR(batch.state().at(theta, 0), 0.5f, 1e-5);
  EXPECT_LE(env.theta_dot(0), 8.0);
  EXPECT_NEAR(batch.reward()[0], -(0.25 + 0.1 * 81.0 + 0.001 * 4.0), 1e-4);
}

TEST(Pendulum, EpisodesLast200StepsAndResetInGymnasiumRanges) {
  ThreadPool pool(1);
  BatchEnv batch(make_env("pendulum", 3), pool, BatchConfig{5, 64});
  batch.reset();
  auto& env = static_cast<PendulumEnv&>(batch.instances());
  for (int i = 0; i < 3; ++i) {
    EXPECT_LE(std::fabs(env.theta(i)), M_PI);
    EXPECT_LE(std::fabs(env.theta_dot(i)), 1.0);
  }
  std::vector<float> zero(3, 0.0f);
  for (int s = 0; s < 199; ++s) {
    batch.step(zero);
    ASSERT_FALSE(batch.done(0)) << s;
  }
  batch.step(zero);
  EXPECT_TRUE(batch.truncated()[0]);
  EXPECT_FALSE(batch.terminated()[0]);
  EXPECT_EQ(batch.last_episode(0).length, 200);
}

TEST(PointReach, MovesReachesGoalAndStaysInArena) {
  ThreadPool pool(1);
  BatchEnv batch(make_env("point-reach", 1), pool, BatchConfig{1, 64});
  batch.set_reward(builtin_reward_kernel("point_reach_sparse").fn());
  batch.reset();
  auto& env = static_cast<PointReachEnv&>(batch.instances());
  env.state(0) = {{0.0f, 0.0f}, {0.0f, 0.0f}, {0.5f, 0.0f}};
  batch.step(std::vector<float>{1.0f, 0.0f});
  EXPECT_NEAR(env.state(0).velocity[0], 0.4f, 1e-6);
  EXPECT_NEAR(env.state(0).position[0], 0.04f, 1e-6);
  EXPECT_EQ(batch.reward()[0], -1.0f);
  EXPECT_FALSE(batch.success()[0]);
  env.state(0).position[0] = 0.45f, env.state(0).velocity[0] = 0.0f;
  batch.step(std::vector<float>{0.0f, 0.0f});
  EXPECT_EQ(batch.reward()[0], 0.0f);
  EXPECT_TRUE(batch.success()[0]);
  // Walls: pushing into the wall clamps the position and stops the motion.
  env.state(0) = {{0.99f, 0.0f}, {1.0f, 0.0f}, {0.0f, 0.0f}};
  batch.step(std::vector<float>{1.0f, 0.0f});
  EXPECT_EQ(env.state(0).position[0], 1.0f);
  EXPECT_EQ(env.state(0).velocity[0], 0.0f);
  // Observation layout matches EnvSpec::goal.
  const GoalObsOffsets at = goal_obs_offsets(point_reach_spec());
  EXPECT_EQ(batch.obs()[at.achieved], 1.0f);
  EXPECT_EQ(batch.obs()[at.desired], 0.0f);
}

TEST(PointReach, SparseKernelAgreesWithGoalConditioning) {
  const EnvSpec& spec = point_reach_spec();
  const GoalConditioning& g = spec.goal;
  ThreadPool pool(1);
  BatchEnv batch(make_env("point-reach", 256), pool, BatchConfig{2, 64});
  batch.set_reward(builtin_reward_kernel(spec.human_reward).fn());
  batch.reset();
  auto& env = static_cast<PointReachEnv&>(batch.instances());
  Rng rng(9, 0);
  for (int i = 0; i < 256; ++i) {  // goals close to the point so both outcomes occur
    env.state(i).goal[0] = env.state(i).position[0] + rng.uniform(-0.15f, 0.15f);
    env.state(i).goal[1] = env.state(i).position[1] + rng.uniform(-0.15f, 0.15f);
  }
  batch.step(std::vector<float>(512, 0.0f));
  int successes = 0;
  for (int i = 0; i < 256; ++i) {
    const float* obs = batch.obs() + i * spec.obs_dim();
    const GoalObsOffsets at = goal_obs_offsets(spec);
    float dx = obs[at.achieved] - obs[at.desired];
    float dy = obs[at.achieved + 1] - obs[at.desired + 1];
    bool ok = std::sqrt(dx * dx + dy * dy) < g.success_distance;
    successes += ok;
    EXPECT_EQ(batch.reward()[i], ok ? g.sparse_success_reward : g.sparse_failure_reward) << i;
    EXPECT_EQ(static_cast<bool>(batch.success()[i]), ok) << i;
  }
  EXPECT_GT(successes, 10);
  EXPECT_LT(successes, 246);
}

TEST(PointReach, GoalsComeFromTheGroupRanges) {
  ThreadPool pool(1);
  BatchEnv batch(make_env("point-reach", 8), pool, BatchConfig{3, 64});
  batch.set_groups({{4, nullptr, {}}, {4, nullptr, GoalRanges{{0.5f, -0.1f}, {0.6f, 0.1f}}}});
  batch.reset();
  for (int i = 4; i < 8; ++i) {
    const float* obs = batch.obs() + i * batch.obs_dim() + goal_obs_offsets(batch.spec()).desired;
    EXPECT_GE(obs[0], 0.5f);
    EXPECT_LE(obs[0], 0.6f);
    EXPECT_LE(std::fabs(obs[1]), 0.1f);
  }
  EXPECT_EQ(find_env_spec("point-reach").max_episode_steps, 50);
}

}  // namespace
}  // namespace curricullm
