// SAC pieces against hand-computed values and finite differences; SAC solves pendulum.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/io.h"
#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "learners/pendulum_solve.h"
#include "learners/sac.h"
#include "robots/pendulum.h"
#include "robots/registry.h"
#include "tests/support/point_reach_sac.h"
#include "tests/support/same_bits.h"
#include "tests/support/thrown_text.h"

namespace curricullm {
namespace {

TEST(SacSquashedGaussian, LogProbMatchesHandComputed) {
  float out[4] = {0.3f, -0.5f, 0.0f, 5.0f};  // two samples, A = 1: (mean, log_std)
  float eps[2] = {0.7f, -0.2f}, u[2], a[2], logp[2];
  squashed_gaussian(1, 2, out, eps, u, a, logp);
  double u0 = 0.3 + std::exp(-0.5) * 0.7, a0 = std::tanh(u0);
  double lp0 = -0.5 * 0.49 + 0.5 - 0.5 * std::log(2 * M_PI) - std::log(1 - a0 * a0 + 1e-6);
  EXPECT_NEAR(u[0], u0, 1e-6);
  EXPECT_NEAR(a[0], a0, 1e-6);
  EXPECT_NEAR(logp[0], lp0, 1e-5);
  // log-std 5 is clamped to SB3's maximum 2.
  EXPECT_NEAR(u[1], std::exp(2.0) * -0.2, 1e-5);
}

TEST(SacSquashedGaussian, BackwardMatchesFiniteDifferences) {
  const int a_dim = 2, b = 3;
  std::vector<float> out = {0.1f, -0.3f, -0.4f, 0.2f, 0.5f, 0.0f,
                            0.3f, -1.0f, -0.2f, 0.4f, 0.1f, -25.0f};  // last log-std is clamped
  std::vector<float> eps = {0.5f, -1.0f, 0.3f, 0.8f, -0.6f, 1.2f};
  std::vector<float> c = {0.7f, -0.4f, 0.2f, 0.9f, -0.5f, 0.3f};  // dL/da
  const float w = 0.37f;
  auto loss = [&](const std::vector<float>& o) {
    std::vector<float> u(a_dim * b), a(a_dim * b), lp(b);
    squashed_gaussian(a_dim, b, o.data(), eps.data(), u.data(), a.data(), lp.data());
    double l = 0;
    for (int j = 0; j < b; ++j) l += w * lp[j];
    for (int k = 0; k < a_dim * b; ++k) l += c[k] * a[k];
    return l;
  };
  std::vector<float> u(a_dim * b), a(a_dim * b), lp(b), d(2 * a_dim * b);
  squashed_gaussian(a_dim, b, out.data(), eps.data(), u.data(), a.data(), lp.data());
  squashed_gaussian_backward(a_dim, b, out.data(), eps.data(), a.data(), c.data(), w, d.data());
  for (size_t k = 0; k < out.size(); ++k) {
    std::vector<float> p = out, m = out;
    p[k] += 1e-3f, m[k] -= 1e-3f;
    double fd = (loss(p) - loss(m)) / 2e-3;
    EXPECT_NEAR(d[k], fd, 3e-3) << k;
  }
  EXPECT_EQ(d[11], 0.0f);  // clamped log-std: no gradient
}

TEST(SacTarget, SoftBellmanTarget) {
  float r[2] = {1.0f, -2.0f}, term[2] = {0.0f, 1.0f}, q1[2] = {3.0f, 5.0f}, q2[2] = {2.5f, 6.0f};
  float lp[2] = {-1.0f, 0.5f}, y[2];
  sac_target(2, r, term, q1, q2, lp, 0.2f, 0.99f, y);
  EXPECT_NEAR(y[0], 1.0 + 0.99 * (2.5 + 0.2), 1e-6);
  EXPECT_FLOAT_EQ(y[1], -2.0f);  // terminated: no bootstrap
}

TEST(SacOptions, SetTheirFieldAndNameWhatIsWrong) {
  SacConfig c = SacConfig::robotics();
  set_sac_option(c, "bf16=true");
  set_sac_option(c, "buffer_size=2000000");
  set_sac_option(c, "learning_starts=0");
  set_sac_option(c, "utd_ratio=0.5");
  set_sac_option(c, "her_k=8");
  set_sac_option(c, "finetune_warmup=10000");
  set_sac_option(c, "finetune_replay=1");
  EXPECT_TRUE(c.bf16);
  EXPECT_TRUE(c.finetune_replay);
  EXPECT_EQ(c.finetune_warmup, 10000);
  EXPECT_EQ(c.buffer_size, 2000000);
  EXPECT_EQ(c.learning_starts, 0);
  EXPECT_EQ(c.utd_ratio, 0.5f);
  EXPECT_EQ(c.her_k, 8);
  EXPECT_EQ(c.learning_rate, SacConfig::robotics().learning_rate);
  EXPECT_EQ(sac_option_names().size(), 16u);
  // Parsing, then (check) the ranges of check_sac_config.
  auto error = [](const std::string& assignment, bool check = false) {
    SacConfig config = SacConfig::robotics();
    return test_support::thrown_text([&] {
      set_sac_option(config, assignment);
      if (check) check_sac_config(config);
    });
  };
  EXPECT_EQ(error("tau"), "--sac 'tau': expected name=value");
  EXPECT_EQ(error("tau=x"), "--sac 'tau=x': 'x' is not a number");
  EXPECT_EQ(error("batch_size=0"), "--sac 'batch_size=0': '0' is not an integer from 1 to 1000000");
  EXPECT_EQ(error("learning_starts=-1"),
            "--sac 'learning_starts=-1': '-1' is not an integer from 0 to 1000000000000");
  EXPECT_EQ(error("bf16=2"), "--sac 'bf16=2': '2' is not 0, 1, true or false");
  EXPECT_EQ(error("her=1").rfind("--sac 'her=1': unknown option 'her' (known: learning_rate, ", 0),
            0u);
  // Values that parse but would break the learner (the log of a zero coefficient, a target
  // network that never moves or overshoots) are refused by name.
  EXPECT_EQ(error("init_ent_coef=0", true), "SAC: init_ent_coef must be > 0, got 0");
  EXPECT_EQ(error("tau=2", true), "SAC: tau must be in (0, 1], got 2");
  EXPECT_EQ(error("gamma=-0.5", true), "SAC: gamma must be in [0, 1], got -0.5");
  EXPECT_EQ(error("learning_rate=0", true), "SAC: learning_rate must be > 0, got 0");
  EXPECT_EQ(error("utd_ratio=-1", true), "SAC: utd_ratio must be >= 0, got -1");
  EXPECT_EQ(error("tau=1", true), "(accepted)");
  SacConfig frozen = SacConfig::robotics();
  frozen.tau = 0;
  EXPECT_THROW(SacLearner(pendulum_spec(), 0, 1, frozen, 1, 0), std::invalid_argument);
}

TEST(SacPresets, KnownNamesOnly) {
  EXPECT_EQ(SacConfig::preset("sb3").batch_size, 256);
  EXPECT_EQ(SacConfig::preset("sb3").actor_hidden, (std::vector<int>{256, 256}));
  EXPECT_EQ(SacConfig::preset("pendulum").batch_size, 64);
  EXPECT_THROW(SacConfig::preset("fast"), std::invalid_argument);
}

// RLtools' pendulum protocol: mean return >= -200 over 10 deterministic episodes within 20k env
// steps.
TEST(SacLearner, SolvesPendulumWithin20kSteps) {
  PendulumSolve s = solve_pendulum(SacConfig::pendulum(), 1, 20000);
  ASSERT_TRUE(s.solved) << "last mean return "
                        << (s.evals.empty() ? 0.0 : s.evals.back().mean_return);
  EXPECT_LE(s.steps, 20000);
  EXPECT_GE(s.evals.back().mean_return, -200.0);
  // The first evaluation (1000 steps, mostly warm-up) is far from solved.
  EXPECT_LT(s.evals.front().mean_return, -500.0);
}

std::vector<float> sharded_sac(int shards, int threads) {
  return test_support::point_reach_sac(shards, threads);
}

// The two critics' passes run as two tasks on a 2-thread pool: the learner is bit for bit the
// same as on one thread (and with no pool at all).
TEST(SacLearner, BitwiseIdenticalForAnyThreadCount) {
  std::vector<float> one = sharded_sac(1, 1), two = sharded_sac(1, 2);
  ASSERT_EQ(one.size(), two.size());
  for (size_t k = 0; k < one.size(); ++k) ASSERT_EQ(one[k], two[k]) << k;
}

// Shards (per-shard replays, streams and batches; fixed-point gradient sums) are a fixed
// decomposition: the same bits for any thread count, and not the plain learner's.
TEST(SacShards, BitwiseIdenticalForAnyThreadCountAndNotThePlainLearner) {
  test_support::expect_same_bits_and_not(sharded_sac(2, 1), sharded_sac(2, 2), sharded_sac(1, 1));
}

// A checkpoint carries every shard's stream and replay: loading it into another learner and
// saving again gives the same bytes.
TEST(SacShards, CheckpointsCarryEveryShardsReplayAndStream) {
  const std::string first = testing::TempDir() + "/sac_sharded_1.ckpt";
  const std::string second = testing::TempDir() + "/sac_sharded_2.ckpt";
  ThreadPool pool(1);
  BatchEnv batch(make_env("point-reach", 8), pool, BatchConfig{3, 4});
  batch.set_reward(builtin_reward_kernel("point_reach_sparse").fn());
  SacConfig c = SacConfig::robotics();
  c.learning_starts = 64;
  c.shards = 4;
  GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kSac, {}, c}, 5));
  trainer.train(8 * 40);
  trainer.save(0, first);
  SacLearner other(batch.spec(), 0, 8, c, 77, 0, &pool);
  other.load(first);
  other.save(second);
  const std::string a = read_file(first), b = read_file(second);
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "re-saved checkpoint differs";
  CheckpointReader r(first);
  for (int g = 0; g < 4; ++g) EXPECT_TRUE(r.has("sac.shard." + std::to_string(g))) << g;
  EXPECT_FALSE(r.has("sac.replay.obs"));
}

TEST(SacShards, BatchesAndEnvsThatDoNotSplitAreRefused) {
  const EnvSpec& spec = find_env_spec("point-reach");
  auto error = [&](int shards, int envs, int batch_size) {
    SacConfig c = SacConfig::robotics();
    c.shards = shards;
    c.batch_size = batch_size;
    try {
      SacLearner l(spec, 0, envs, c, 1, 0, nullptr);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(error(3, 6, 256), "SacLearner: batch_size 256 does not split into 3 shards");
  EXPECT_EQ(error(4, 6, 256), "SacLearner: 6 envs do not split into 4 equal shards");
  EXPECT_EQ(error(2, 6, 256), "(accepted)");
}

TEST(SacPresets, RoboticsIsTheTunedGoalEnvPreset) {
  SacConfig r = SacConfig::preset("robotics");
  EXPECT_EQ(r.actor_hidden, (std::vector<int>{128, 128}));
  EXPECT_FLOAT_EQ(r.gamma, 0.95f);
  EXPECT_FLOAT_EQ(r.tau, 0.05f);
  EXPECT_FLOAT_EQ(r.learning_rate, 1e-3f);
  EXPECT_FLOAT_EQ(r.utd_ratio, 0.25f);
  EXPECT_TRUE(r.normalize_obs);
}

}  // namespace
}  // namespace curricullm
