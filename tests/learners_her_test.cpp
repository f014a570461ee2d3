// HER "future" relabelling on hand-made episodes, episode bookkeeping in the replay ring, and
// HER + SAC against SAC alone on point-reach's sparse reward.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "learners/replay.h"
#include "robots/point_reach.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

// Adds one point-reach transition for env 0 of a 1-env buffer: the point moves from x0 to x1
// (y = 0) with the desired goal (0.9, 0.9) in the observation; obs[2] tags the step.
void add_step(ReplayBuffer& rb, float x0, float x1, float tag, bool done) {
  rb.prepare_slot();
  float obs[6] = {x0, 0.0f, tag, 0.0f, 0.9f, 0.9f};
  float next[6] = {x1, 0.0f, tag, 0.0f, 0.9f, 0.9f};
  std::copy(obs, obs + 6, rb.obs_rows());
  rb.action_rows()[0] = 0.5f, rb.action_rows()[1] = 0.0f;
  std::copy(next, next + 6, rb.next_obs_rows());
  float reward = -1.0f;
  uint8_t term = 0, d = done ? 1 : 0;
  rb.commit(&reward, &term, &d);
}

TEST(Her, FutureRelabellingOnAHandMadeEpisode) {
  const HerRelabelling her = her_relabelling(point_reach_spec(), 4);
  const GoalConditioning& g = her.goal;
  ReplayBuffer rb;
  rb.init(6, 2, 1, 100);
  // Episode: x = 0.0 -> 0.3 -> 0.6 -> 0.9 -> 1.0 (steps tagged 0..3), then one unfinished step.
  const float xs[] = {0.0f, 0.3f, 0.6f, 0.9f, 1.0f};
  for (int t = 0; t < 4; ++t) add_step(rb, xs[t], xs[t + 1], static_cast<float>(t), t == 3);
  add_step(rb, 0.0f, 0.05f, 9.0f, false);  // a running episode: never sampled by HER
  EXPECT_EQ(rb.episode_length(0), 4);
  EXPECT_EQ(rb.episode_length(4), 0);
  Rng rng(5, 0);
  SampledBatch b;
  const int n = 200;
  b.resize(6, 2, n);
  rb.sample_her(n, her, rng, b);
  const int virtual_count = static_cast<int>((1.0 - 1.0 / 5) * n);  // 160
  std::set<int> relabelled_futures;
  for (int j = 0; j < n; ++j) {
    const float* o = b.obs.data() + j * 6;
    const float* nx = b.next_obs.data() + j * 6;
    int t = static_cast<int>(o[2]);
    ASSERT_GE(t, 0);
    ASSERT_LE(t, 3) << "sampled the running episode";
    EXPECT_EQ(o[0], xs[t]);
    EXPECT_EQ(nx[0], xs[t + 1]);
    if (j < n - virtual_count) {  // real transitions keep their goal and reward
      EXPECT_EQ(o[4], 0.9f);
      EXPECT_EQ(b.rewards[j], -1.0f);
      continue;
    }
    // The new goal is the achieved goal (next position) of a step t' >= t of the episode.
    EXPECT_EQ(o[4], nx[4]);
    EXPECT_EQ(o[5], 0.0f);
    EXPECT_EQ(nx[5], 0.0f);
    int future = -1;
    for (int f = t; f < 4; ++f)
      if (o[4] == xs[f + 1]) future = f;
    ASSERT_GE(future, t) << "goal " << o[4] << " is not a future achieved goal of step " << t;
    relabelled_futures.insert(future - t);
    float expected = std::fabs(xs[t + 1] - o[4]) < g.success_distance ? 0.0f : -1.0f;
    EXPECT_EQ(b.rewards[j], expected);
    EXPECT_EQ(b.terminated[j], 0.0f);
  }
  // Offsets 0 (the step's own outcome, reward 0) to 3 all occur.
  EXPECT_EQ(relabelled_futures, (std::set<int>{0, 1, 2, 3}));
}

TEST(Her, OverwrittenEpisodesAreNeverRelabelled) {
  const HerRelabelling her = her_relabelling(point_reach_spec(), 4);
  ReplayBuffer rb;
  rb.init(6, 2, 1, 6);                                                               // 6 slots
  for (int t = 0; t < 4; ++t) add_step(rb, 0.1f * t, 0.1f * (t + 1), 1.0f, t == 3);  // A
  for (int t = 0; t < 3; ++t) add_step(rb, 0.1f * t, 0.1f * (t + 1), 2.0f, t == 2);  // B
  // B's last step overwrote slot 0 (A's first): A is invalid, B (slots 4, 5, 0) is whole.
  EXPECT_EQ(rb.episode_length(1), 0);
  EXPECT_EQ(rb.episode_length(3), 0);
  EXPECT_EQ(rb.episode_length(4), 3);
  EXPECT_EQ(rb.episode_length(0), 3);
  EXPECT_EQ(rb.episode_start(0), 4);
  Rng rng(1, 0);
  SampledBatch b;
  b.resize(6, 2, 64);
  rb.sample_her(64, her, rng, b);
  for (int j = 0; j < 64; ++j) EXPECT_EQ(b.obs[j * 6 + 2], 2.0f) << j;
}

TEST(Her, NeedsAFinishedEpisodeAndAGoalConditionedEnv) {
  ReplayBuffer rb;
  rb.init(6, 2, 1, 10);
  add_step(rb, 0, 0.1f, 0, false);
  SampledBatch b;
  b.resize(6, 2, 4);
  Rng rng(1, 0);
  EXPECT_THROW(rb.sample_her(4, her_relabelling(point_reach_spec(), 4), rng, b), std::logic_error);
  EXPECT_THROW(SacLearner(
                   find_env_spec("pendulum"), 0, 1,
                   [] {
                     SacConfig c;
                     c.her = true;
                     return c;
                   }(),
                   1, 0),
               std::invalid_argument);
}

// SAC on point-reach's sparse reward, with or without HER: success rate of the deterministic
// policy on 100 evaluation episodes after `steps` env steps.
double point_reach_success(bool her, int64_t steps) {
  SacConfig c = SacConfig::pendulum();
  c.actor_hidden = c.critic_hidden = {64, 64};
  c.batch_size = 128;
  c.learning_rate = 1e-3f;
  c.her = her;
  ThreadPool pool(1);
  RewardKernel sparse = builtin_reward_kernel("point_reach_sparse");
  BatchEnv batch(make_env("point-reach", 1), pool, BatchConfig{1, 64});
  batch.set_reward(sparse.fn());
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kSac, {}, c}, 1));
  trainer.train(steps);
  BatchEnv eval(make_env("point-reach", 100), pool, BatchConfig{100, 64});
  eval.set_reward(sparse.fn());
  return evaluate_policy(eval, trainer.learner(0).policy(), EvalOptions{1, 0}).success_rate;
}

TEST(Her, HerSacReachesNinetyPercentWhereSparseSacDoesNot) {
  double with_her = point_reach_success(true, 3000);
  double without = point_reach_success(false, 3000);
  EXPECT_GE(with_her, 0.9);
  EXPECT_LE(without, with_her - 0.5) << "HER " << with_her << ", SAC alone " << without;
}

}  // namespace
}  // namespace curricullm
