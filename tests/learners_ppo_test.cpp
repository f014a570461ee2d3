// PPO pieces against hand-computed values (losses, gradients, GAE) and the learner's
// determinism across thread counts.
#include <gtest/gtest.h>

#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "core/batch_env.h"
#include "core/io.h"
#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "learners/ppo.h"
#include "robots/registry.h"
#include "tests/support/pendulum_ppo.h"
#include "tests/support/same_bits.h"
#include "tests/support/thrown_text.h"

namespace curricullm {
namespace {

constexpr double kLog2Pi = 1.8378770664093453;

struct TwoSamples {
  // A = 2 actions, c = 2 samples.
  std::vector<float> mu = {0.1f, -0.2f, 0.4f, 0.0f};
  std::vector<float> log_std = {-0.1f, 0.2f};
  std::vector<float> value = {0.5f, -1.0f};
  std::vector<float> actions = {0.3f, -0.5f, -0.6f, 0.2f};
  std::vector<float> old_mu = {0.0f, -0.1f, 0.5f, 0.1f};
  std::vector<float> old_sigma = {1.0f, 1.1f};
  std::vector<float> old_logp = {-2.0f, -2.9f};
  std::vector<float> old_value = {0.2f, -0.3f};
  std::vector<float> returns = {1.0f, -0.1f};
  std::vector<float> adv = {1.5f, -0.7f};
  PpoLossInput input() const {
    PpoLossInput in;
    in.action_dim = 2, in.count = 2;
    in.mu = mu.data(), in.log_std = log_std.data(), in.value = value.data();
    in.actions = actions.data(), in.old_mu = old_mu.data(), in.old_sigma = old_sigma.data();
    in.old_logp = old_logp.data(), in.old_value = old_value.data();
    in.returns = returns.data(), in.advantages = adv.data();
    return in;
  }
};

double logp(const float* a, const float* mu, const float* log_std) {
  double l = 0;
  for (int k = 0; k < 2; ++k) {
    double s = std::exp(log_std[k]), d = (a[k] - mu[k]) / s;
    l += -0.5 * d * d - log_std[k] - 0.5 * kLog2Pi;
  }
  return l;
}

// The loss written out by hand (rsl_rl's formulas), summed over the samples.
double hand_loss(const PpoConfig& cfg, const TwoSamples& t, double* surrogate, double* value,
                 double* kl) {
  double s_sum = 0, v_sum = 0, kl_sum = 0;
  for (int j = 0; j < 2; ++j) {
    double r = std::exp(logp(&t.actions[2 * j], &t.mu[2 * j], t.log_std.data()) - t.old_logp[j]);
    double a = t.adv[j];
    s_sum += std::max(-a * r, -a * std::clamp(r, 1.0 - cfg.clip, 1.0 + cfg.clip));
    double v = t.value[j], vo = t.old_value[j], ret = t.returns[j];
    double vc = vo + std::clamp(v - vo, -double(cfg.clip), double(cfg.clip));
    v_sum += std::max((v - ret) * (v - ret), (vc - ret) * (vc - ret));
    for (int k = 0; k < 2; ++k) {
      double sn = std::exp(t.log_std[k]), so = t.old_sigma[k];
      double dm = t.old_mu[2 * j + k] - t.mu[2 * j + k];
      kl_sum += std::log(sn / so) + (so * so + dm * dm) / (2 * sn * sn) - 0.5;
    }
  }
  if (surrogate) *surrogate = s_sum;
  if (value) *value = v_sum;
  if (kl) *kl = kl_sum;
  return s_sum + cfg.value_coef * v_sum;
}

TEST(PpoLoss, TermsEqualHandComputedValues) {
  PpoConfig cfg;
  TwoSamples t;
  std::vector<float> d_mu(4), d_value(2), d_log_std(2, 0.0f);
  PpoLossSums sums;
  ppo_loss_terms(cfg, t.input(), 0.5f, d_mu.data(), d_value.data(), d_log_std.data(), sums);
  double surrogate, value, kl;
  hand_loss(cfg, t, &surrogate, &value, &kl);
  EXPECT_NEAR(sums.surrogate, surrogate, 1e-5);
  EXPECT_NEAR(sums.value, value, 1e-5);
  EXPECT_NEAR(sums.kl, kl, 1e-5);
  // Sample 0: V moved +0.3 from V_old = 0.2, clipped to 0.4: max(0.5^2, 0.6^2) = 0.36.
  // Sample 1: V moved -0.7 from -0.3, clipped to -0.5: max(0.9^2, 0.4^2) = 0.81.
  EXPECT_NEAR(value, 0.36 + 0.81, 1e-6);
}

// With zero advantages only the bounds loss moves the means: 2 c (mu - 1) past +1, 2 c (mu + 1)
// past -1, nothing inside.
TEST(PpoLoss, BoundsLossPullsMeansInsideTheActionRange) {
  PpoConfig cfg;
  ASSERT_FLOAT_EQ(cfg.bounds_loss_coef, 0.01f);
  TwoSamples t;
  t.mu = {1.5f, -0.2f, -3.0f, 0.9f};
  t.adv = {0.0f, 0.0f};
  std::vector<float> d_mu(4), d_value(2), d_log_std(2, 0.0f);
  PpoLossSums sums;
  ppo_loss_terms(cfg, t.input(), 0.5f, d_mu.data(), d_value.data(), d_log_std.data(), sums);
  EXPECT_FLOAT_EQ(d_mu[0], 2 * 0.01f * 0.5f * 0.5f);
  EXPECT_FLOAT_EQ(d_mu[1], 0.0f);
  EXPECT_FLOAT_EQ(d_mu[2], 2 * 0.01f * -2.0f * 0.5f);
  EXPECT_FLOAT_EQ(d_mu[3], 0.0f);
  EXPECT_NEAR(sums.bounds, 0.01 * (0.25 + 4.0), 1e-7);
  cfg.bounds_loss_coef = 0;
  PpoLossSums off;
  ppo_loss_terms(cfg, t.input(), 0.5f, d_mu.data(), d_value.data(), d_log_std.data(), off);
  EXPECT_EQ(d_mu[0], 0.0f);
  EXPECT_EQ(off.bounds, 0.0);
}

TEST(PpoLoss, GradientsMatchFiniteDifferences) {
  PpoConfig cfg;
  TwoSamples t;
  std::vector<float> d_mu(4), d_value(2), d_log_std(2, 0.0f);
  PpoLossSums sums;
  ppo_loss_terms(cfg, t.input(), 1.0f, d_mu.data(), d_value.data(), d_log_std.data(), sums);
  const float h = 1e-3f;
  auto fd = [&](std::vector<float>& v, size_t k) {
    float keep = v[k];
    v[k] = keep + h;
    double plus = hand_loss(cfg, t, nullptr, nullptr, nullptr);
    v[k] = keep - h;
    double minus = hand_loss(cfg, t, nullptr, nullptr, nullptr);
    v[k] = keep;
    return (plus - minus) / (2 * h);
  };
  for (size_t k = 0; k < 4; ++k) EXPECT_NEAR(d_mu[k], fd(t.mu, k), 2e-3) << "mu " << k;
  for (size_t k = 0; k < 2; ++k) EXPECT_NEAR(d_value[k], fd(t.value, k), 2e-3) << "value " << k;
  for (size_t k = 0; k < 2; ++k)
    EXPECT_NEAR(d_log_std[k], fd(t.log_std, k), 2e-3) << "log_std " << k;
}

TEST(PpoLoss, ClippedRatioStopsTheGradient) {
  PpoConfig cfg;
  TwoSamples t;
  t.old_logp = {-10.0f, -10.0f};  // ratio ~ e^8 >> 1.2
  t.adv = {1.0f, 1.0f};           // positive advantage: the clipped term is the max
  std::vector<float> d_mu(4), d_value(2), d_log_std(2, 0.0f);
  PpoLossSums sums;
  ppo_loss_terms(cfg, t.input(), 1.0f, d_mu.data(), d_value.data(), d_log_std.data(), sums);
  for (float g : d_mu) EXPECT_EQ(g, 0.0f);
  EXPECT_EQ(sums.clipped, 2.0);
  EXPECT_NEAR(sums.surrogate, -2 * 1.2, 1e-6);
}

TEST(PpoGae, MatchesHandComputedRecursion) {
  // 1 env, 3 steps; the episode ends after step 1 (index 1).
  float rewards[] = {1.0f, 2.0f, 3.0f}, dones[] = {0, 1, 0}, values[] = {0.5f, 0.4f, 0.3f};
  float last[] = {0.2f}, adv[3], ret[3];
  compute_gae(3, 1, 0.9f, 0.8f, rewards, dones, values, last, adv, ret);
  double a2 = 3 + 0.9 * 0.2 - 0.3;
  double a1 = 2 - 0.4;  // done: no bootstrap, no carry-over
  double a0 = (1 + 0.9 * 0.4 - 0.5) + 0.9 * 0.8 * a1;
  EXPECT_NEAR(adv[2], a2, 1e-6);
  EXPECT_NEAR(adv[1], a1, 1e-6);
  EXPECT_NEAR(adv[0], a0, 1e-6);
  EXPECT_NEAR(ret[0], a0 + 0.5, 1e-6);
}

TEST(PpoEntropy, DiagonalGaussian) {
  float log_std[] = {0.0f, std::log(2.0f)};
  EXPECT_NEAR(gaussian_entropy(log_std, 2), 2 * (0.5 + 0.5 * kLog2Pi) + std::log(2.0), 1e-6);
}

// One PPO iteration on pendulum with 32 envs: parameters after it, for a thread count.
FloatBuffer params_after_iteration(int threads) {
  ThreadPool pool(threads);
  BatchEnv batch(make_env("pendulum", 32), pool, BatchConfig{4, 8});
  batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
  PpoConfig cfg;
  cfg.actor_hidden = cfg.critic_hidden = {32, 32};
  cfg.steps_per_env = 16;
  cfg.chunk = 64;
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, cfg, {}}, 7));
  trainer.train(32 * 16 * 2);
  return static_cast<PpoLearner&>(trainer.learner(0)).params();
}

// The pendulum's reward times two, for the reward_scale test.
RewardKernelFn g_pendulum_reward = nullptr;
void doubled_pendulum_reward(const float* const* columns, int64_t begin, int64_t end, float* out) {
  g_pendulum_reward(columns, begin, end, out);
  for (int64_t i = begin; i < end; ++i) out[i] *= 2.0f;
}

// Parameters after two iterations with the given reward kernel and reward_scale.
FloatBuffer params_with_reward(RewardKernelFn reward, float reward_scale) {
  ThreadPool pool(1);
  BatchEnv batch(make_env("pendulum", 32), pool, BatchConfig{4, 8});
  batch.set_reward(reward);
  PpoConfig cfg;
  cfg.actor_hidden = cfg.critic_hidden = {32, 32};
  cfg.steps_per_env = 16;
  cfg.reward_scale = reward_scale;
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, cfg, {}}, 7));
  trainer.train(32 * 16 * 2);
  return static_cast<PpoLearner&>(trainer.learner(0)).params();
}

// reward_scale multiplies what the learner stores: scale 2 on r learns exactly what scale 1
// learns on 2 r (and differs from scale 1 on r: the clipped value loss is absolute).
TEST(PpoLearner, RewardScaleMultipliesTheStoredRewards) {
  g_pendulum_reward = builtin_reward_kernel("pendulum_gym").fn();
  FloatBuffer scaled = params_with_reward(g_pendulum_reward, 2.0f);
  FloatBuffer doubled = params_with_reward(doubled_pendulum_reward, 1.0f);
  FloatBuffer plain = params_with_reward(g_pendulum_reward, 1.0f);
  ASSERT_EQ(scaled.size(), doubled.size());
  size_t differ = 0;
  for (size_t k = 0; k < scaled.size(); ++k) {
    ASSERT_EQ(scaled[k], doubled[k]) << k;
    differ += scaled[k] != plain[k];
  }
  EXPECT_GT(differ, scaled.size() / 2);
}

TEST(PpoOptions, SetByNameWithErrorsThatNameTheOption) {
  PpoConfig c;
  set_ppo_option(c, "learning_rate=3e-4");
  set_ppo_option(c, "adaptive_lr=0");
  set_ppo_option(c, "epochs=8");
  set_ppo_option(c, "reward_scale=0.02");
  EXPECT_EQ(c.learning_rate, 3e-4f);
  EXPECT_FALSE(c.adaptive_lr);
  EXPECT_EQ(c.epochs, 8);
  EXPECT_EQ(c.reward_scale, 0.02f);
  EXPECT_EQ(ppo_option_names().size(), 19u);
  auto error = [&](const std::string& assignment) {
    return test_support::thrown_text([&] { set_ppo_option(c, assignment); });
  };
  EXPECT_EQ(error("epochs"), "--ppo 'epochs': expected name=value");
  EXPECT_EQ(error("clip=x"), "--ppo 'clip=x': 'x' is not a number");
  EXPECT_EQ(error("clip=inf"), "--ppo 'clip=inf': 'inf' is not a number");
  EXPECT_EQ(error("reward_scale=1e39"),
            "--ppo 'reward_scale=1e39': '1e39' is beyond float's range (±3.4e38)");
  EXPECT_EQ(error("epochs=2.5"), "--ppo 'epochs=2.5': '2.5' is not an integer from 1 to 1000000");
  EXPECT_EQ(error("adaptive_lr=yes"), "--ppo 'adaptive_lr=yes': 'yes' is not 0, 1, true or false");
  EXPECT_EQ(error("lr=1").rfind("--ppo 'lr=1': unknown option 'lr' (known: init_noise_std, "
                                "steps_per_env, epochs,",
                                0),
            0u);
  EXPECT_EQ(c.epochs, 8);  // a refused option changes nothing
}

// Values that parse but would break the update (a negative discount, a zero step size, a
// reward scaled away) are refused by name, however they were set; the edges stay accepted.
TEST(PpoOptions, CheckNamesTheFieldOutOfRange) {
  auto error = [](const std::string& assignment) {
    PpoConfig config;
    return test_support::thrown_text([&] {
      set_ppo_option(config, assignment);
      check_ppo_config(config);
    });
  };
  EXPECT_EQ(error("gamma=1.5"), "PPO: gamma must be in [0, 1], got 1.5");
  EXPECT_EQ(error("lambda=-0.1"), "PPO: lambda must be in [0, 1], got -0.1");
  EXPECT_EQ(error("learning_rate=0"), "PPO: learning_rate must be > 0, got 0");
  EXPECT_EQ(error("clip=0"), "PPO: clip must be > 0, got 0");
  EXPECT_EQ(error("init_noise_std=-1"), "PPO: init_noise_std must be > 0, got -1");
  EXPECT_EQ(error("reward_scale=0"), "PPO: reward_scale must be > 0, got 0");
  EXPECT_EQ(error("entropy_coef=-0.01"), "PPO: entropy_coef must be >= 0, got -0.01");
  EXPECT_EQ(error("max_grad_norm=-1"), "PPO: max_grad_norm must be >= 0, got -1");
  for (const char* edge : {"gamma=1", "lambda=0", "max_grad_norm=0", "desired_kl=0", "value_coef=0",
                           "bounds_loss_coef=0"})
    EXPECT_EQ(error(edge), "(accepted)") << edge;
  PpoConfig frozen;
  frozen.epochs = 0;  // set in code, not by an option
  EXPECT_EQ(test_support::thrown_text([&] { check_ppo_config(frozen); }),
            "PPO: epochs must be >= 1, got 0");
}

TEST(PpoLearner, BitwiseIdenticalForAnyThreadCount) {
  FloatBuffer one = params_after_iteration(1), two = params_after_iteration(2);
  ASSERT_EQ(one.size(), two.size());
  for (size_t k = 0; k < one.size(); ++k) ASSERT_EQ(one[k], two[k]) << k;
}

TEST(PpoLearner, ImprovesPendulumReturn) {
  using namespace test_support;
  ThreadPool pool(2);
  BatchEnv batch(make_env("pendulum", kPendulumEnvs), pool, BatchConfig{5, 16});
  batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
  PpoConfig cfg = pendulum_ppo_config();
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, cfg, {}}, 3));
  std::vector<double> step_reward;
  trainer.train(int64_t{kPendulumEnvs} * cfg.steps_per_env * kPendulumUpdates,
                [&](const GroupMetrics& m) {
                  step_reward.push_back(m.mean_step_reward);
                  EXPECT_EQ(m.losses.size(), 8u);
                  EXPECT_GT(m.losses[4], 0.0);  // learning rate
                  return true;
                });
  expect_learned(step_reward);
}

// The first minibatch of every update compares the network with the rollout it produced
// itself: ratio 1 and KL 0 exactly (in subtask 1 and in a fine-tune from a checkpoint, with
// chunks that split the rollout and the minibatch differently).
TEST(PpoLearner, FirstMinibatchOfEveryUpdateSeesRatioOneAndKlZero) {
  const std::string ckpt = testing::TempDir() + "/ppo_first_minibatch.ckpt";
  for (int phase = 0; phase < 2; ++phase) {
    ThreadPool pool(2);
    BatchEnv batch(make_env("ant", 24), pool, BatchConfig{static_cast<uint64_t>(4 + phase), 8});
    batch.set_reward(builtin_reward_kernel("ant_human").fn());
    PpoConfig cfg;
    cfg.actor_hidden = cfg.critic_hidden = {64, 64};
    cfg.steps_per_env = 8;
    cfg.chunk = 40;  // rollout steps of 24 envs in one chunk, minibatches of 48 in two
    GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, cfg, {}}, 9 + phase));
    auto& ppo = static_cast<PpoLearner&>(trainer.learner(0));
    if (phase == 1) trainer.init_from(0, ckpt);
    int updates = 0;
    trainer.train(24 * 8 * 4, [&](const GroupMetrics& m) {
      ++updates;
      EXPECT_EQ(ppo.first_minibatch_max_abs_log_ratio(), 0.0) << "phase " << phase;
      EXPECT_EQ(ppo.first_minibatch_kl(), 0.0) << "phase " << phase;
      EXPECT_GT(m.losses[3], 0.0);  // the later minibatches do move the policy
      return true;
    });
    EXPECT_EQ(updates, 4);
    if (phase == 0) trainer.save(0, ckpt);
  }
}

// A fine-tune (init_from) carries what rsl_rl's resume carries: networks, normaliser, Adam's
// moments and step, and the adaptive learning rate, bit for bit.
TEST(PpoLearner, FineTuneContinuesWithTheSavedOptimiserState) {
  const std::string ckpt = testing::TempDir() + "/ppo_fine_tune.ckpt";
  ThreadPool pool(1);
  PpoConfig cfg;
  cfg.actor_hidden = cfg.critic_hidden = {32, 32};
  cfg.steps_per_env = 16;
  BatchEnv batch(make_env("pendulum", 32), pool, BatchConfig{5, 16});
  batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, cfg, {}}, 3));
  trainer.train(32 * 16 * 3);
  trainer.save(0, ckpt);
  const auto& trained = static_cast<const PpoLearner&>(trainer.learner(0));
  ASSERT_NE(trained.learning_rate(), cfg.learning_rate);  // the schedule has moved it
  BatchEnv other(make_env("pendulum", 32), pool, BatchConfig{6, 16});
  PpoLearner fine(other.spec(), 0, 32, cfg, 99, 0, pool);
  fine.init_from(ckpt);
  EXPECT_EQ(fine.learning_rate(), trained.learning_rate());
  EXPECT_EQ(fine.adam().step, trained.adam().step);
  ASSERT_EQ(fine.adam().m.size(), trained.adam().m.size());
  for (size_t k = 0; k < fine.adam().m.size(); ++k) {
    ASSERT_EQ(fine.adam().m[k], trained.adam().m[k]) << k;
    ASSERT_EQ(fine.adam().v[k], trained.adam().v[k]) << k;
    ASSERT_EQ(fine.params()[k], trained.params()[k]) << k;
  }
  EXPECT_EQ(fine.normalizer().count, trained.normalizer().count);
  EXPECT_EQ(fine.env_steps(), 0);  // counters start again: a new task
}

// Parameters after `iterations` PPO iterations on pendulum with 32 envs and `shards` shards.
FloatBuffer sharded_params(int shards, int threads, int iterations) {
  PpoConfig cfg;
  cfg.actor_hidden = cfg.critic_hidden = {32, 32};
  cfg.steps_per_env = 16;
  cfg.chunk = 64;
  cfg.shards = shards;
  ThreadPool pool(threads);
  BatchEnv batch(make_env("pendulum", 32), pool, BatchConfig{4, 8});
  batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, cfg, {}}, 7));
  trainer.train(32 * 16 * iterations);
  return static_cast<PpoLearner&>(trainer.learner(0)).params();
}

// Shards are a fixed decomposition: the same bits for any thread count, different from the
// unsharded learner (other noise streams, per-shard permutations, fixed-point sums).
TEST(PpoShards, BitwiseIdenticalForAnyThreadCountAndNotThePlainLearner) {
  test_support::expect_same_bits_and_not(sharded_params(4, 1, 2), sharded_params(4, 2, 2),
                                         sharded_params(1, 1, 2));
}

// A checkpoint carries every shard's noise stream (for an exact resume on any rank count):
// loading it into another learner and saving again gives the same bytes.
TEST(PpoShards, CheckpointsCarryEveryShardsStream) {
  const std::string first = testing::TempDir() + "/ppo_sharded_1.ckpt";
  const std::string second = testing::TempDir() + "/ppo_sharded_2.ckpt";
  PpoConfig cfg;
  cfg.actor_hidden = cfg.critic_hidden = {32, 32};
  cfg.steps_per_env = 16;
  cfg.shards = 2;
  ThreadPool pool(1);
  BatchEnv batch(make_env("pendulum", 32), pool, BatchConfig{4, 8});
  batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, cfg, {}}, 7));
  trainer.train(32 * 16);
  trainer.save(0, first);
  PpoLearner other(batch.spec(), 0, 32, cfg, 99, 0, pool);
  other.load(first);
  other.save(second);
  const std::string a = read_file(first), b = read_file(second);
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  CheckpointReader r(first);
  ASSERT_EQ(r.count<uint64_t>("ppo.shard_rngs"), 8u);
  std::vector<uint64_t> rngs(8);
  r.get("ppo.shard_rngs", std::span<uint64_t>(rngs));
  EXPECT_EQ(rngs[0], 7u);  // seed
  EXPECT_EQ(rngs[1], kLearnerStreamBase);
  EXPECT_EQ(rngs[5], kLearnerStreamBase + (1ull << 32));  // shard 1's own stream
  EXPECT_GT(rngs[6], 0u);                                 // which has been drawn from
}

TEST(PpoShards, EnvsThatDoNotSplitAreRefused) {
  ThreadPool pool(1);
  const EnvSpec& spec = find_env_spec("pendulum");
  auto error = [&](int shards, ShardPlacement placement) {
    PpoConfig cfg;
    cfg.shards = shards;
    try {
      PpoLearner l(spec, 0, 30, cfg, 1, 0, pool, placement);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(error(4, {}), "PpoLearner: 30 envs do not split into 4 equal shards");
  EXPECT_EQ(error(300, {}), "PpoLearner: shards must be 1 to 256 (got 300)");
  EXPECT_EQ(error(4, {3, 2}), "PpoLearner: shards [3, 5) of 4 do not exist");
  // Holding 1 of 2 shards needs a second rank.
  EXPECT_EQ(error(2, {0, 1}), "PpoLearner: 1 shards on each of 1 ranks is not 2 shards");
  EXPECT_EQ(error(2, {}), "(accepted)");
}

}  // namespace
}  // namespace curricullm
