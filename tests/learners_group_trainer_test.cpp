// GroupTrainer: K learners on K env groups of one batch, concurrently and deterministically;
// per-group reports and checkpoints; PPO on `ant` improves the return and command tracking of
// its training episodes within a test-sized budget.
#include <gtest/gtest.h>

#include <filesystem>
#include <vector>

#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

PpoConfig small_ppo() {
  PpoConfig c;
  c.actor_hidden = c.critic_hidden = {32, 32};
  c.steps_per_env = 16;
  c.chunk = 32;
  return c;
}

struct TwoGroupRun {
  std::vector<FloatBuffer> params;
  std::vector<int> reports_per_group = {0, 0};
  std::vector<int64_t> last_steps = {0, 0};
};

TwoGroupRun run_two_groups(int threads) {
  ThreadPool pool(threads);
  BatchEnv batch(make_env("pendulum", 40), pool, BatchConfig{9, 8});
  RewardKernel r = builtin_reward_kernel("pendulum_gym");
  batch.set_groups({{16, r.fn(), {}}, {24, r.fn(), {}}});
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, small_ppo(), {}}, 21));
  TwoGroupRun out;
  trainer.train(16 * 16 * 3, [&](const GroupMetrics& m) {
    out.reports_per_group[m.group] += 1;
    out.last_steps[m.group] = m.env_steps;
    EXPECT_EQ(m.loss_names->size(), m.losses.size());
    return true;
  });
  for (int g = 0; g < 2; ++g)
    out.params.push_back(static_cast<PpoLearner&>(trainer.learner(g)).params());
  return out;
}

TEST(GroupTrainer, GroupsTrainConcurrentlyAndBitwiseDeterministically) {
  TwoGroupRun one = run_two_groups(1), two = run_two_groups(2);
  for (int g = 0; g < 2; ++g) {
    EXPECT_EQ(one.reports_per_group[g], 3);
    ASSERT_EQ(one.params[g].size(), two.params[g].size());
    for (size_t k = 0; k < one.params[g].size(); ++k) ASSERT_EQ(one.params[g][k], two.params[g][k]);
  }
  EXPECT_EQ(one.last_steps[0], 16 * 16 * 3);
  EXPECT_EQ(one.last_steps[1], 24 * 16 * 3);
  // The groups are independent learners (own Rng streams and data).
  EXPECT_NE(one.params[0][0], one.params[1][0]);
}

TEST(GroupTrainer, RejectsLearnersThatDoNotCoverTheGroups) {
  ThreadPool pool(1);
  BatchEnv batch(make_env("pendulum", 8), pool, BatchConfig{1, 8});
  batch.set_groups({{4, nullptr, {}}, {4, nullptr, {}}});
  std::vector<std::unique_ptr<Learner>> ls;
  ls.push_back(std::make_unique<PpoLearner>(batch.spec(), 0, 4, small_ppo(), 1, 0, pool));
  ls.push_back(std::make_unique<PpoLearner>(batch.spec(), 0, 4, small_ppo(), 1, 1, pool));
  try {
    GroupTrainer t(batch, std::move(ls));
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "GroupTrainer: learner 1 does not cover env group 1 [4, 8)");
  }
}

TEST(GroupTrainer, PerGroupCheckpointsAndFineTuning) {
  ThreadPool pool(1);
  BatchEnv batch(make_env("pendulum", 8), pool, BatchConfig{1, 8});
  RewardKernel r = builtin_reward_kernel("pendulum_gym");
  batch.set_groups({{4, r.fn(), {}}, {4, r.fn(), {}}});
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, small_ppo(), {}}, 3));
  trainer.train(4 * 16);
  std::string path = std::filesystem::temp_directory_path().string() + "/gt_group0.ckpt";
  trainer.save(0, path);
  // Candidate 1 starts from candidate 0's policy (the curriculum's fine-tuning).
  trainer.init_from(1, path);
  auto& a = static_cast<PpoLearner&>(trainer.learner(0));
  auto& b = static_cast<PpoLearner&>(trainer.learner(1));
  for (size_t k = 0; k < a.params().size(); ++k) ASSERT_EQ(a.params()[k], b.params()[k]);
  EXPECT_EQ(b.updates(), 1);  // its own counters stay
}

// PPO (the humanoid recipe's defaults) on ant with a fixed forward command of 0.5 m/s:
// 32 envs x 24 steps x 60 iterations = 46k env steps. The training episodes' mean reward per
// step and their tracking error improve over the initial (std 1.0) policy (the first thing the
// policy learns is to keep its joints off their stops, which the reward penalises: from the
// armature build's -3.1 at the first iteration; tracking follows later, so 30 iterations no
// longer showed it). Beating a policy that stands still (tracking error 0.5 m/s) takes far more
// steps: see the README's ant run.
TEST(GroupTrainer, PpoImprovesAntTrainingReturnAndTracking) {
  ThreadPool pool(2);
  BatchEnv batch(make_env("ant", 32), pool, BatchConfig{1, 16});
  RewardKernel r = builtin_reward_kernel("ant_human");
  batch.set_groups({{32, r.fn(), GoalRanges{{0.5f, 0.0f, 0.0f}, {0.5f, 0.0f, 0.0f}}}});
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, PpoConfig{}, {}}, 1));
  std::vector<double> step_reward, tracking_sum, episodes;
  const int tracking = metric_index(batch.spec(), "tracking_error");
  constexpr size_t kIterations = 60;
  trainer.train(32 * 24 * kIterations, [&](const GroupMetrics& m) {
    step_reward.push_back(m.mean_step_reward);
    tracking_sum.push_back(m.mean_metrics[tracking] * m.episodes);
    episodes.push_back(m.episodes);
    return true;
  });
  ASSERT_EQ(step_reward.size(), kIterations);
  auto window = [](const std::vector<double>& v, size_t a, size_t b) {
    double s = 0;
    for (size_t k = a; k < b; ++k) s += v[k];
    return s;
  };
  double first_reward = window(step_reward, 0, 8) / 8,
         last_reward = window(step_reward, kIterations - 8, kIterations) / 8;
  const size_t quarter = kIterations / 4;
  double first_track = window(tracking_sum, 0, quarter) / window(episodes, 0, quarter);
  double last_track = window(tracking_sum, kIterations - quarter, kIterations) /
                      window(episodes, kIterations - quarter, kIterations);
  EXPECT_GT(last_reward, first_reward + 0.3) << first_reward << " -> " << last_reward;
  EXPECT_LT(last_track, first_track - 0.1) << first_track << " -> " << last_track;
}

}  // namespace
}  // namespace curricullm

namespace curricullm {
namespace {

// Deterministic evaluation of K policies on K groups (the curriculum's candidate rollouts).
TEST(Evaluate, PerGroupPoliciesAndPartialEpisodes) {
  ThreadPool pool(2);
  BatchEnv batch(make_env("pendulum", 6), pool, BatchConfig{1, 2});
  RewardKernel r = builtin_reward_kernel("pendulum_gym");
  batch.set_groups({{2, r.fn(), {}}, {4, r.fn(), {}}});
  auto learners = make_group_learners(batch, {Algo::kPpo, small_ppo(), {}}, 5);
  Policy a = learners[0]->policy(), b = learners[1]->policy();
  std::vector<const Policy*> ps = {&a, &b};
  std::vector<EvalResult> full = evaluate_policies(batch, ps, EvalOptions{2, 0});
  ASSERT_EQ(full.size(), 2u);
  EXPECT_EQ(full[0].episodes.size(), 4u);  // 2 envs x 2 episodes
  EXPECT_EQ(full[1].episodes.size(), 8u);
  for (const EpisodeRecord& e : full[1].episodes) EXPECT_EQ(e.length, 200);
  int steps_seen = 0;
  std::vector<EvalResult> part =
      evaluate_policies(batch, ps, EvalOptions{1, 50}, [&](const BatchEnv&) { ++steps_seen; });
  EXPECT_EQ(steps_seen, 50);
  EXPECT_EQ(part[1].episodes.size(), 4u);
  EXPECT_EQ(part[1].episodes[0].length, 50);
  EXPECT_EQ(part[1].episodes[0].cause, kCauseRunning);
  // Same policies, fresh batch with the same seed: identical returns.
  BatchEnv again(make_env("pendulum", 6), pool, BatchConfig{1, 3});
  again.set_groups({{2, r.fn(), {}}, {4, r.fn(), {}}});
  std::vector<EvalResult> twice = evaluate_policies(again, ps, EvalOptions{2, 0});
  for (size_t k = 0; k < 8; ++k)
    EXPECT_EQ(twice[1].episodes[k].episode_return, full[1].episodes[k].episode_return);
  EvalResult pooled = evaluate_policy(again, a, EvalOptions{1, 0});
  EXPECT_EQ(pooled.episodes.size(), 6u);
}

}  // namespace
}  // namespace curricullm
