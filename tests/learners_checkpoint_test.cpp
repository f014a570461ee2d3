// Checkpoints: save -> load -> continue is bitwise identical to an uninterrupted run (PPO and
// SAC, replay included); corrupt, truncated, foreign and mismatched files fail naming the file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/io.h"
#include "kernels/reward_kernel.h"
#include "learners/checkpoint.h"
#include "learners/ppo.h"
#include "learners/sac.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

std::string temp_path(const std::string& name) {
  std::string dir = std::filesystem::temp_directory_path().string() + "/curricullm_ckpt_test";
  make_directories(dir);
  return dir + "/" + name;
}

struct Env {
  ThreadPool pool{1};
  BatchEnv batch;
  std::vector<float> actions;
  explicit Env(int n, uint64_t seed) : batch(make_env("pendulum", n), pool, BatchConfig{seed, 8}) {
    batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
    batch.reset();
    actions.assign(n, 0.0f);
  }
  // The driver loop without GroupTrainer, so a learner object can be swapped mid-run.
  void drive(Learner& l, int steps) {
    for (int s = 0; s < steps; ++s) {
      l.act(batch, actions.data());
      batch.step(actions);
      l.observe(batch);
      if (l.update_due()) l.update();
    }
  }
};

PpoConfig small_ppo() {
  PpoConfig c;
  c.actor_hidden = c.critic_hidden = {16, 16};
  c.steps_per_env = 8;
  return c;
}

SacConfig small_sac() {
  SacConfig c = SacConfig::pendulum();
  c.learning_starts = 50;
  c.batch_size = 32;
  return c;
}

TEST(Checkpoint, PpoSaveLoadContinueIsBitwiseIdentical) {
  const EnvSpec& spec = find_env_spec("pendulum");
  Env a(8, 3), b(8, 3);
  ThreadPool pool(2);
  PpoLearner uninterrupted(spec, 0, 8, small_ppo(), 11, 0, pool);
  a.drive(uninterrupted, 16);
  a.drive(uninterrupted, 16);
  PpoLearner first(spec, 0, 8, small_ppo(), 11, 0, pool);
  b.drive(first, 16);
  std::string path = temp_path("ppo.ckpt");
  first.save(path);
  PpoLearner resumed(spec, 0, 8, small_ppo(), 999, 0, pool);  // other seed: RNG comes from file
  resumed.load(path);
  EXPECT_EQ(resumed.env_steps(), first.env_steps());
  EXPECT_EQ(resumed.learning_rate(), first.learning_rate());
  b.drive(resumed, 16);
  ASSERT_EQ(uninterrupted.params().size(), resumed.params().size());
  for (size_t k = 0; k < resumed.params().size(); ++k)
    ASSERT_EQ(uninterrupted.params()[k], resumed.params()[k]) << k;
  EXPECT_EQ(uninterrupted.updates(), 4);
  EXPECT_EQ(resumed.updates(), 4);
}

TEST(Checkpoint, SacSaveLoadContinueIsBitwiseIdentical) {
  const EnvSpec& spec = find_env_spec("pendulum");
  Env a(1, 4), b(1, 4);
  SacLearner uninterrupted(spec, 0, 1, small_sac(), 5, 0);
  a.drive(uninterrupted, 300);
  SacLearner first(spec, 0, 1, small_sac(), 5, 0);
  b.drive(first, 150);
  std::string path = temp_path("sac.ckpt");
  first.save(path);
  SacLearner resumed(spec, 0, 1, small_sac(), 77, 0);
  resumed.load(path);
  EXPECT_EQ(resumed.replay().size(), 150);
  b.drive(resumed, 150);
  for (auto [x, y] : {std::pair{&uninterrupted.actor_params(), &resumed.actor_params()},
                      std::pair{&uninterrupted.critic_params(), &resumed.critic_params()},
                      std::pair{&uninterrupted.target_params(), &resumed.target_params()}})
    for (size_t k = 0; k < x->size(); ++k) ASSERT_EQ((*x)[k], (*y)[k]) << k;
  EXPECT_EQ(uninterrupted.ent_coef(), resumed.ent_coef());
  EXPECT_EQ(uninterrupted.gradient_steps(), resumed.gradient_steps());
}

// SB3's load: a SAC fine-tune starts from the saved networks, entropy coefficient and the three
// optimisers' states, with an empty replay buffer and fresh counters.
TEST(Checkpoint, SacFineTuneCarriesOptimisersAndEntropyCoefficient) {
  const EnvSpec& spec = find_env_spec("pendulum");
  Env a(1, 4);
  SacLearner trained(spec, 0, 1, small_sac(), 5, 0);
  a.drive(trained, 200);
  ASSERT_GT(trained.gradient_steps(), 0);
  std::string path = temp_path("sac_fine_tune.ckpt");
  trained.save(path);
  SacLearner tuned(spec, 0, 1, small_sac(), 6, 0);
  tuned.init_from(path);
  EXPECT_EQ(tuned.ent_coef(), trained.ent_coef());
  for (auto [x, y] : {std::pair{&trained.actor_adam(), &tuned.actor_adam()},
                      std::pair{&trained.critic_adam(), &tuned.critic_adam()},
                      std::pair{&trained.alpha_adam(), &tuned.alpha_adam()}}) {
    EXPECT_EQ(x->step, y->step);
    ASSERT_EQ(x->m.size(), y->m.size());
    for (size_t k = 0; k < x->m.size(); ++k) {
      ASSERT_EQ(x->m[k], y->m[k]) << k;
      ASSERT_EQ(x->v[k], y->v[k]) << k;
    }
  }
  EXPECT_EQ(tuned.replay().size(), 0);
  EXPECT_EQ(tuned.env_steps(), 0);
  EXPECT_EQ(tuned.gradient_steps(), 0);
}

// A pendulum SAC learner trained 200 steps, saved as `name`: what the fine-tune tests load.
std::string trained_sac_checkpoint(const std::string& name) {
  Env a(1, 4);
  SacLearner trained(find_env_spec("pendulum"), 0, 1, small_sac(), 5, 0);
  a.drive(trained, 200);
  const std::string path = temp_path(name);
  trained.save(path);
  return path;
}

// finetune_warmup: a fine-tune's first actions are its loaded policy's samples, not uniform
// noise, and its updates wait for that many env steps.
TEST(Checkpoint, SacFineTuneWarmsUpWithItsOwnPolicy) {
  const EnvSpec& spec = find_env_spec("pendulum");
  const std::string path = trained_sac_checkpoint("sac_warmup.ckpt");
  auto first_actions = [&](SacConfig c) {
    SacLearner l(spec, 0, 4, c, 6, 0);
    l.init_from(path);
    Env e(4, 9);
    l.act(e.batch, e.actions.data());
    return e.actions;
  };
  SacConfig warm = small_sac(), from_policy = small_sac();
  warm.finetune_warmup = 40;
  from_policy.learning_starts = 0;  // the policy acts from the first step
  EXPECT_EQ(first_actions(warm), first_actions(from_policy));
  EXPECT_NE(first_actions(small_sac()), first_actions(from_policy));  // uniform before 50 steps
  SacLearner tuned(spec, 0, 4, warm, 6, 0);
  tuned.init_from(path);
  Env e(4, 9);
  e.drive(tuned, 10);  // 40 env steps: not yet past the warm-up
  EXPECT_EQ(tuned.gradient_steps(), 0);
  e.drive(tuned, 1);
  EXPECT_GT(tuned.gradient_steps(), 0);
  // A fresh learner ignores it.
  SacLearner fresh(spec, 0, 4, warm, 6, 0);
  Env f(4, 9);
  f.drive(fresh, 11);  // 44 steps < learning_starts 50
  EXPECT_EQ(fresh.gradient_steps(), 0);
}

// finetune_learning_rate: a fine-tune learns as a learner whose learning_rate it is, and keeps it
// across an exact resume (the checkpoint says it is a fine-tune).
TEST(Checkpoint, SacFineTuneLearningRateIsKeptAcrossAResume) {
  const EnvSpec& spec = find_env_spec("pendulum");
  const std::string path = trained_sac_checkpoint("sac_finetune_lr.ckpt");
  SacConfig slow = small_sac(), plain = small_sac();
  slow.finetune_learning_rate = 1e-4f;
  plain.learning_rate = 1e-4f;
  auto tuned_params = [&](const SacConfig& c, bool resume_midway) {
    auto l = std::make_unique<SacLearner>(spec, 0, 1, c, 6, 0);
    l->init_from(path);
    Env e(1, 9);
    e.drive(*l, 60);
    if (resume_midway) {
      const std::string mid = temp_path("sac_finetune_lr_mid.ckpt");
      l->save(mid);
      l = std::make_unique<SacLearner>(spec, 0, 1, c, 6, 0);
      l->load(mid);
    }
    e.drive(*l, 40);
    EXPECT_GT(l->gradient_steps(), 0);
    return l->actor_params();
  };
  const FloatBuffer want = tuned_params(plain, false);
  EXPECT_EQ(tuned_params(slow, false), want);
  EXPECT_EQ(tuned_params(slow, true), want);
  EXPECT_NE(tuned_params(small_sac(), false), want);
}

TEST(Checkpoint, PolicyOnlyLoadAndFineTuneInit) {
  const EnvSpec& spec = find_env_spec("pendulum");
  Env e(8, 1);
  ThreadPool pool(1);
  PpoLearner l(spec, 0, 8, small_ppo(), 2, 0, pool);
  e.drive(l, 16);
  std::string path = temp_path("policy.ckpt");
  l.save(path);
  Policy p = load_policy(path);
  EXPECT_EQ(p.algo, Algo::kPpo);
  EXPECT_EQ(p.env, "pendulum");
  Policy q = l.policy();
  ASSERT_EQ(p.params.size(), q.params.size());
  for (size_t k = 0; k < p.params.size(); ++k) ASSERT_EQ(p.params[k], q.params[k]);
  EXPECT_EQ(p.normalizer.mean, q.normalizer.mean);
  float obs[3] = {0.5f, -0.2f, 1.0f}, a1, a2;
  PolicyRunner(p, 1).act(obs, 1, 3, &a1);
  PolicyRunner(q, 1).act(obs, 1, 3, &a2);
  EXPECT_EQ(a1, a2);
  PpoLearner tuned(spec, 0, 8, small_ppo(), 3, 0, pool);
  tuned.init_from(path);
  for (size_t k = 0; k < l.params().size(); ++k) ASSERT_EQ(tuned.params()[k], l.params()[k]);
  EXPECT_EQ(tuned.env_steps(), 0);
  EXPECT_EQ(tuned.updates(), 0);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

// Sampled actions (eval --sample-actions) are the learners' own distributions: PPO's mean plus
// its state-independent std (now part of the policy file), SAC's tanh-squashed Gaussian with the
// log-std clamp; noise from the Rng given per row. A PPO file without the log-std acts by its
// mean only and says so; a SAC file may not carry one.
TEST(Checkpoint, PoliciesSampleAsTheirLearnersAct) {
  const EnvSpec& spec = find_env_spec("pendulum");
  ThreadPool pool(1);
  float obs[3] = {0.5f, -0.2f, 1.0f};
  auto sampled = [&](const Policy& p, float& z) {
    Rng rng(5, 7), copy = rng;
    z = copy.normal();
    float a = 0;
    PolicyRunner(p, 1).sample(obs, 1, 3, &rng, &a);
    return a;
  };
  auto mean_of = [&](const Policy& p) {
    float a = 0;
    PolicyRunner(p, 1).act(obs, 1, 3, &a);
    return a;
  };
  {
    Env e(8, 1);
    PpoLearner l(spec, 0, 8, small_ppo(), 2, 0, pool);
    e.drive(l, 16);
    const std::string path = temp_path("ppo_sampling.ckpt");
    l.save(path);
    const Policy p = load_policy(path);
    ASSERT_EQ(p.log_std.size(), 1u);
    EXPECT_EQ(p.log_std[0], l.params()[l.log_std_offset()]);
    float z = 0;
    const float a = sampled(p, z);
    EXPECT_FLOAT_EQ(a, mean_of(p) + std::exp(p.log_std[0]) * z);
    EXPECT_NE(a, mean_of(p));
    Policy old = l.policy();
    old.log_std.clear();
    CheckpointWriter w;
    old.save(w);
    const std::string old_path = temp_path("ppo_without_log_std.ckpt");
    w.save(old_path);
    const Policy loaded = load_policy(old_path);
    EXPECT_FALSE(loaded.can_sample());
    EXPECT_EQ(mean_of(loaded), mean_of(p));
    EXPECT_EQ(error_of([&] { sampled(loaded, z); }), kPolicyCannotSample);
    EXPECT_EQ(std::string(kPolicyCannotSample),
              "this PPO policy holds no log-std (its file has no policy.log_std, nor a ppo.params "
              "that holds its actor): it acts by its mean only, so it cannot be evaluated with "
              "sampled actions");
    // A learner file from before policy.log_std: the log-std is the end of its ppo.params.
    CheckpointWriter with_params;
    old.save(with_params);
    with_params.put("ppo.params", std::span<const float>(l.params().data(), l.params().size()));
    const std::string learner_path = temp_path("ppo_learner_without_log_std.ckpt");
    with_params.save(learner_path);
    const Policy from_params = load_policy(learner_path);
    ASSERT_TRUE(from_params.can_sample());
    EXPECT_EQ(from_params.log_std, p.log_std);
    EXPECT_EQ(sampled(from_params, z), a);
    // Parameters that do not begin with the policy's actor are not taken for its log-std.
    FloatBuffer foreign = l.params();
    foreign[0] += 1.0f;
    CheckpointWriter with_foreign;
    old.save(with_foreign);
    with_foreign.put("ppo.params", std::span<const float>(foreign.data(), foreign.size()));
    const std::string foreign_path = temp_path("ppo_foreign_params.ckpt");
    with_foreign.save(foreign_path);
    EXPECT_FALSE(load_policy(foreign_path).can_sample());
    BatchEnv batch(make_env("pendulum", 2), pool, BatchConfig{3, 8});
    batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
    EvalOptions o;
    o.sample_actions = true;
    EXPECT_EQ(error_of([&] { evaluate_policy(batch, loaded, o); }), kPolicyCannotSample);
  }
  {
    Env e(1, 2);
    SacLearner l(spec, 0, 1, small_sac(), 4, 0);
    e.drive(l, 80);
    const std::string path = temp_path("sac_sampling.ckpt");
    l.save(path);
    const Policy p = load_policy(path);
    EXPECT_TRUE(p.log_std.empty());
    EXPECT_TRUE(p.can_sample());
    float input[3];
    p.normalizer.normalize(obs, 1, 3, input);
    MlpWorkspace ws;
    ws.resize(p.actor, 1);
    const float* out = mlp_forward(p.actor, p.params.data(), input, 1, ws);
    const float mean = out[0], log_std = std::clamp(out[1], -20.0f, 2.0f);
    float z = 0;
    const float a = sampled(p, z);
    EXPECT_FLOAT_EQ(a, std::tanh(mean + std::exp(log_std) * z));
    EXPECT_NE(a, mean_of(p));
    EXPECT_FLOAT_EQ(mean_of(p), std::tanh(mean));
    Policy with = p;
    with.log_std.assign(1, 0.0f);
    CheckpointWriter w;
    with.save(w);
    const std::string bad = temp_path("sac_with_log_std.ckpt");
    w.save(bad);
    EXPECT_EQ(error_of([&] { load_policy(bad); }), bad + ": a sac policy holds no policy.log_std");
  }
}

// A reward kernel for the relabelling test: twice column 0 (the pendulum's theta).
void twice_theta(const float* const* columns, int64_t begin, int64_t end, float* reward) {
  for (int64_t i = begin; i < end; ++i) reward[i] = 2.0f * columns[0][i];
}

// finetune_replay: the fine-tune starts with the checkpoint's replay, every reward recomputed
// by its own task code from the states kept with each transition (the pre-reset state where an
// episode ended), acts with its policy from the first step and updates at once.
TEST(Checkpoint, SacFineTuneCarriesTheReplayWithItsRewardsRecomputed) {
  const EnvSpec& spec = find_env_spec("pendulum");
  SacConfig carry = small_sac();
  carry.finetune_replay = true;
  Env a(2, 4);
  SacLearner trained(spec, 0, 2, carry, 5, 0);
  a.drive(trained, 250);  // past the pendulum's 200-step episodes: one reset per env
  ASSERT_TRUE(trained.replay().has_states());
  ASSERT_EQ(trained.replay().finished_episodes(), 2);
  const std::string path = temp_path("sac_carry.ckpt");
  trained.save(path);
  const int64_t rows = trained.replay().size();
  ASSERT_EQ(rows, 500);

  // The same task code: every stored reward comes back bit for bit, the episodes' last steps
  // (rows 398, 399) included; the policy acts from the first step and updates start at once.
  SacLearner same(spec, 0, 2, carry, 6, 0);
  same.init_from(path);
  Env b(2, 9);
  b.drive(same, 1);
  EXPECT_EQ(same.replay().size(), rows + 2);
  for (int64_t r = 0; r < rows; ++r)
    ASSERT_EQ(same.replay().reward(r), trained.replay().reward(r)) << r;
  EXPECT_EQ(same.gradient_steps(), 2);  // utd_ratio 1: one per transition of its 2 envs
  SacConfig policy_acts = small_sac();
  policy_acts.learning_starts = 0;
  SacLearner reference(spec, 0, 2, policy_acts, 6, 0);
  reference.init_from(path);
  Env c(2, 9), d(2, 9);
  SacLearner fresh_carry(spec, 0, 2, carry, 6, 0);
  fresh_carry.init_from(path);
  fresh_carry.act(c.batch, c.actions.data());
  reference.act(d.batch, d.actions.data());
  EXPECT_EQ(c.actions, d.actions);

  // Another task code (here: none, so only the env's bonus, 0 on the pendulum) relabels them all.
  SacLearner other(spec, 0, 2, carry, 6, 0);
  other.init_from(path);
  Env e(2, 9);
  e.batch.set_reward(nullptr);
  e.drive(other, 1);
  for (int64_t r = 0; r < rows; ++r) ASSERT_EQ(other.replay().reward(r), 0.0f) << r;
  bool nonzero = false;
  for (int64_t r = 0; r < rows; ++r) nonzero = nonzero || trained.replay().reward(r) != 0.0f;
  EXPECT_TRUE(nonzero);
  // A kernel of its own (twice the stored theta column) is run over every stored row.
  SacLearner doubled(spec, 0, 2, carry, 6, 0);
  doubled.init_from(path);
  Env g(2, 9);
  g.batch.set_reward(&twice_theta);
  g.drive(doubled, 1);
  for (int64_t r = 0; r < rows; ++r)
    ASSERT_EQ(doubled.replay().reward(r),
              2.0f * trained.replay().states().at(0, static_cast<int>(r)))
        << r;

  // A checkpoint without states (a run without the option) is refused by name; so are HER and
  // shards, and a learner without the option keeps SB3's empty buffer.
  const std::string plain = trained_sac_checkpoint("sac_plain_for_carry.ckpt");
  SacLearner refused(spec, 0, 1, carry, 6, 0);  // the plain file's one env
  EXPECT_EQ(error_of([&] { refused.init_from(plain); }),
            plain +
                ": its replay buffer holds no env states (it was written without --sac "
                "finetune_replay=1, which keeps them to recompute its rewards for another task "
                "code)");
  SacLearner empty(spec, 0, 2, small_sac(), 6, 0);
  empty.init_from(path);
  EXPECT_EQ(empty.replay().size(), 0);
  SacConfig sharded = carry;
  sharded.shards = 2;
  EXPECT_EQ(error_of([&] { SacLearner(spec, 0, 2, sharded, 6, 0); }),
            "SAC option finetune_replay=1 needs shards=1 and no HER (the carried replay is one "
            "buffer whose rewards its task code recomputes; HER's rewards are the env's own)");
}

TEST(Checkpoint, CorruptTruncatedForeignAndMismatchedFilesFailNamingTheFile) {
  const EnvSpec& spec = find_env_spec("pendulum");
  ThreadPool pool(1);
  PpoLearner l(spec, 0, 4, small_ppo(), 1, 0, pool);
  std::string good = temp_path("good.ckpt");
  l.save(good);
  std::string bytes = read_file(good);
  auto variant = [&](const std::string& name, const std::string& data) {
    std::string p = temp_path(name);
    write_file_atomic(p, data);
    return p;
  };
  PpoLearner target(spec, 0, 4, small_ppo(), 1, 0, pool);
  std::string flipped = bytes;
  flipped[flipped.size() / 2] ^= 0x40;
  std::string p1 = variant("flipped.ckpt", flipped);
  EXPECT_EQ(error_of([&] { target.load(p1); }), p1 + ": checksum mismatch");
  std::string p2 = variant("short.ckpt", bytes.substr(0, bytes.size() - 100));
  EXPECT_EQ(error_of([&] { target.load(p2); }).rfind(p2 + ": truncated (", 0), 0u);
  std::string p3 = variant("notes.txt", "hello, this is not a checkpoint\n");
  EXPECT_EQ(error_of([&] { target.load(p3); }), p3 + ": not a CurricuLLM checkpoint");
  std::string future = bytes;
  future[8] = 7;
  std::string p4 = variant("future.ckpt", future);
  EXPECT_EQ(error_of([&] { target.load(p4); }).rfind(p4 + ": version 7 not supported", 0), 0u);
  std::string missing = temp_path("missing.ckpt");
  std::filesystem::remove(missing);
  EXPECT_EQ(error_of([&] { target.load(missing); }).rfind("cannot read " + missing, 0), 0u);
  // A SAC checkpoint is foreign to PPO; other network shapes do not fit.
  SacLearner sac(spec, 0, 1, small_sac(), 1, 0);
  std::string p5 = temp_path("sac_foreign.ckpt");
  sac.save(p5);
  EXPECT_EQ(error_of([&] { target.load(p5); }), p5 + ": holds a sac learner, expected ppo");
  PpoConfig wide = small_ppo();
  wide.actor_hidden = {32, 32};
  PpoLearner other(spec, 0, 4, wide, 1, 0, pool);
  EXPECT_EQ(error_of([&] { other.load(good); }),
            good + ": actor [3, 16, 16, 1] elu does not match [3, 32, 32, 1] elu");
  PpoLearner ant(find_env_spec("ant"), 0, 4, small_ppo(), 1, 0, pool);
  EXPECT_EQ(error_of([&] { ant.init_from(good); }).rfind(good + ": trained on 'pendulum'", 0), 0u);
  // An intact checkpoint still loads after all that.
  EXPECT_EQ(error_of([&] { target.load(good); }), "(no error)");
}

TEST(Checkpoint, PpoRefusesToSaveMidRollout) {
  const EnvSpec& spec = find_env_spec("pendulum");
  Env e(4, 1);
  ThreadPool pool(1);
  PpoLearner l(spec, 0, 4, small_ppo(), 1, 0, pool);
  e.drive(l, 3);
  EXPECT_THROW(l.save(temp_path("mid.ckpt")), std::logic_error);
}

}  // namespace
// A type's persist() is one field list: the writer stores what the reader loads, and a
// shape that does not fit is an error naming the file.
// save() writes exactly bytes() (the header's checksum over the fields one by one), and a
// reader gets every field back.
TEST(CheckpointWriter, TheSavedFileIsItsBytesAndReadsBack) {
  CheckpointWriter w;
  std::vector<float> big(100000);
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<float>(i) * 0.5f;
  w.put("big", std::span<const float>(big));
  w.put_string("empty", "");
  w.put_value("count", int64_t{42});
  const std::string path =
      std::filesystem::temp_directory_path().string() + "/curricullm_writer_test.ckpt";
  w.save(path);
  const std::string file = read_file(path);
  EXPECT_TRUE(file == w.bytes());
  EXPECT_EQ(file.size(), 32u + (4 + 3 + 8 + 400000) + (4 + 5 + 8) + (4 + 5 + 8 + 8));
  CheckpointReader r(path);
  std::vector<float> back(big.size());
  r.get("big", std::span<float>(back));
  EXPECT_TRUE(back == big);
  EXPECT_EQ(r.get_string("empty"), "");
  EXPECT_EQ(r.get_value<int64_t>("count"), 42);
  std::filesystem::remove(path);
}

TEST(CheckpointFields, OneListSavesAndLoadsAdamNormaliserAndRng) {
  AdamState adam;
  adam.resize(3);
  adam.m = {1, 2, 3};
  adam.v = {4, 5, 6};
  adam.step = 7;
  ObsNormalizer norm;
  norm.init(2, true);
  const float rows[4] = {1, 2, 3, 5};
  norm.update(rows, 2, 2);
  Rng rng(11, 3);
  rng.uniform();
  CheckpointWriter w;
  CheckpointFields out(w);
  persist(out, "adam", adam);
  persist(out, "norm", norm);
  persist(out, "rng", rng);
  CheckpointReader r("mem.ckpt", w.bytes());
  CheckpointFields in(r);
  AdamState adam2;
  adam2.resize(3);
  persist(in, "adam", adam2);
  EXPECT_EQ(adam2.m, adam.m);
  EXPECT_EQ(adam2.v, adam.v);
  EXPECT_EQ(adam2.step, 7);
  ObsNormalizer norm2;
  norm2.init(2, false);
  persist(in, "norm", norm2);
  EXPECT_TRUE(norm2.enabled);
  EXPECT_EQ(norm2.mean, norm.mean);
  EXPECT_EQ(norm2.m2, norm.m2);
  EXPECT_EQ(norm2.scale, norm.scale);  // refreshed on load
  Rng rng2(0, 0);
  persist(in, "rng", rng2);
  EXPECT_EQ(rng2.uniform(), rng.uniform());
  ObsNormalizer wide;
  wide.init(3, false);
  try {
    persist(in, "norm", wide);
    ADD_FAILURE() << "accepted";
  } catch (const CheckpointError& e) {
    EXPECT_STREQ(e.what(), "mem.ckpt: normaliser 'norm' has 2 features, expected 3");
  }
  AdamState longer;
  longer.resize(4);
  try {
    persist(in, "adam", longer);
    ADD_FAILURE() << "accepted";
  } catch (const CheckpointError& e) {
    EXPECT_STREQ(e.what(), "mem.ckpt: field 'adam.m' has 12 bytes, expected 16");
  }
}

TEST(CheckpointFields, APolicyReadsItsArchitectureFromTheFileAndABadOneIsNamed) {
  Policy p;
  p.algo = Algo::kSac;
  p.env = "pendulum";
  p.obs_dim = 3;
  p.action_dim = 1;
  p.actor = Mlp({3, 5, 2}, Activation::kRelu);
  p.params.assign(p.actor.num_params(), 0.25f);
  p.normalizer.init(3, true);
  CheckpointWriter w;
  p.save(w);
  Policy q = Policy::load(CheckpointReader("mem.ckpt", w.bytes()));
  EXPECT_EQ(q.algo, Algo::kSac);
  EXPECT_EQ(q.env, "pendulum");
  EXPECT_EQ(q.actor.describe(), "[3, 5, 2] relu");
  EXPECT_EQ(q.params, p.params);
  EXPECT_TRUE(q.normalizer.enabled);
  auto load_error = [](Policy bad) {
    CheckpointWriter out;
    bad.save(out);
    return error_of([&] { Policy::load(CheckpointReader("bad.ckpt", out.bytes())); });
  };
  Policy two_actions = p;
  two_actions.action_dim = 2;
  EXPECT_EQ(load_error(two_actions),
            "bad.ckpt: policy network [3, 5, 2] relu does not fit obs 3 / actions 2");
  // A diverged training's weights pass the checksum; they are refused by name, not met as a
  // NaN action in a rollout.
  Policy diverged = p;
  diverged.params[7] = std::nanf("");
  EXPECT_EQ(load_error(diverged),
            "bad.ckpt: field 'policy.params' holds a non-finite value at index 7 (a diverged "
            "training?)");
  Policy infinite_mean = p;
  infinite_mean.normalizer.mean[2] = -HUGE_VAL;
  EXPECT_EQ(load_error(infinite_mean),
            "bad.ckpt: field 'policy.norm.mean' holds a non-finite value at index 2 (a diverged "
            "training?)");
  Policy nan_m2 = p;
  nan_m2.normalizer.m2[0] = std::nan("");
  EXPECT_EQ(load_error(nan_m2),
            "bad.ckpt: field 'policy.norm.m2' holds a non-finite value at index 0 (a diverged "
            "training?)");
  Policy nan_count = p;
  nan_count.normalizer.count = HUGE_VAL;
  EXPECT_EQ(load_error(nan_count),
            "bad.ckpt: field 'policy.norm.count' holds a non-finite value at index 0 (a diverged "
            "training?)");
  std::vector<int32_t> zero_width = {3, 0, 2};
  CheckpointWriter forged;
  forged.put_string("policy.algo", "sac");
  forged.put_string("policy.env", "pendulum");
  forged.put_value<int32_t>("policy.obs_dim", 3);
  forged.put_value<int32_t>("policy.action_dim", 1);
  forged.put("policy.sizes", std::span<const int32_t>(zero_width));
  forged.put_string("policy.activation", "relu");
  EXPECT_EQ(error_of([&] { Policy::load(CheckpointReader("forged.ckpt", forged.bytes())); }),
            "forged.ckpt: bad policy network: Mlp: layer sizes must be >= 1 (got [3, 0, 2] relu)");
  CheckpointWriter foreign;
  foreign.put_string("policy.algo", "td3");
  EXPECT_EQ(error_of([&] { Policy::load(CheckpointReader("td3.ckpt", foreign.bytes())); }),
            "td3.ckpt: unknown policy kind 'td3'");
}

}  // namespace curricullm
