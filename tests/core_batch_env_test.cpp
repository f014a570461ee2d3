// BatchEnv on a tiny deterministic fake env (no physics): bookkeeping, auto-reset, groups,
// error messages, determinism across thread counts and block sizes.
#include <gtest/gtest.h>

#include <cmath>
#include <csignal>
#include <limits>
#include <vector>

#include "core/batch_env.h"
#include "core/kernel_guard.h"

namespace curricullm {
namespace {

// 1-d walker: position += 5 * action + noise; terminates ("fell") when |x| > 3; success when
// |x - goal| < 0.5. The goal is drawn from the group's range at reset.
const EnvSpec& walker_spec() {
  static EnvSpec s = [] {
    EnvSpec e;
    e.name = "walker";
    e.schema = Schema({{"x", 1, "m", {1.0f}, "position"}, {"goal", 1, "m", {0.5f}, "goal"}});
    e.obs = ObsLayout({{"x", 1, "position"}, {"goal", 1, "goal"}});
    e.action_dim = 1;
    e.max_episode_steps = 7;
    e.goal_space = {{"goal", -1, 1, -2, 2, "m", "goal position"}};
    e.termination_causes = {"fell"};
    return e;
  }();
  return s;
}

class Walker : public EnvInstances {
 public:
  explicit Walker(int n) : x_(n), goal_(n), resets_(n, 0) {}
  const EnvSpec& spec() const override { return walker_spec(); }
  int num_envs() const override { return static_cast<int>(x_.size()); }
  void reset(int i, Rng& rng, const GoalRanges& g) override {
    x_[i] = rng.uniform(-0.1f, 0.1f);
    goal_[i] = rng.uniform(g.lo[0], g.hi[0]);
    ++resets_[i];
  }
  void step(int i, const float* a, Rng& rng, const GoalRanges&) override {
    x_[i] += 5 * a[0] + 0.1f * rng.normal();
  }
  void write_state(int i, StateRow& row) override {
    row.set(0, x_[i]);
    row.set(1, goal_[i]);
  }
  void write_obs(int i, float* obs) override { obs[0] = x_[i], obs[1] = goal_[i]; }
  EnvStatus status(int i) override {
    EnvStatus s;
    s.cause = std::fabs(x_[i]) > 3 ? kFirstEnvCause : kCauseRunning;
    s.success = std::fabs(x_[i] - goal_[i]) < 0.5f;
    s.reward_bonus = 0.01f;
    return s;
  }
  std::vector<float> x_, goal_;
  std::vector<int> resets_;
};

// Reward kernel: -|x - goal| in raw units (goal column holds goal * 0.5).
void distance_kernel(const float* const* c, int64_t b, int64_t e, float* r) {
  for (int64_t i = b; i < e; ++i) r[i] = -std::fabs(c[0][i] - 2.0f * c[1][i]);
}
void constant_kernel(const float* const*, int64_t b, int64_t e, float* r) {
  for (int64_t i = b; i < e; ++i) r[i] = 1.0f;
}

TEST(BatchEnv, WritesNormalisedStateAndObs) {
  ThreadPool pool(1);
  BatchEnv batch(std::make_unique<Walker>(4), pool, BatchConfig{3, 2});
  batch.reset();
  auto& w = static_cast<Walker&>(batch.instances());
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(batch.state().at(0, i), w.x_[i]);
    EXPECT_EQ(batch.state().at(1, i), 0.5f * w.goal_[i]);
    EXPECT_EQ(batch.obs()[2 * i], w.x_[i]);
    EXPECT_GE(w.goal_[i], -1.0f);
    EXPECT_LE(w.goal_[i], 1.0f);
  }
}

// Records the action it is given; its spec's action_bound is 2.5.
class ActionRecorder : public EnvInstances {
 public:
  ActionRecorder() : spec_(walker_spec()) { spec_.action_bound = 2.5f; }
  const EnvSpec& spec() const override { return spec_; }
  int num_envs() const override { return 3; }
  void reset(int, Rng&, const GoalRanges&) override {}
  void step(int i, const float* a, Rng&, const GoalRanges&) override { seen_[i] = a[0]; }
  void write_state(int, StateRow&) override {}
  void write_obs(int, float* obs) override { obs[0] = obs[1] = 0; }
  EnvStatus status(int) override { return EnvStatus{}; }
  EnvSpec spec_;
  float seen_[3] = {};
};

TEST(BatchEnv, ClampsActionsToTheEnvsOwnBound) {
  ThreadPool pool(1);
  BatchEnv batch(std::make_unique<ActionRecorder>(), pool, BatchConfig{3, 1});
  batch.reset();
  batch.step(std::vector<float>{-7.0f, 2.0f, 40.0f});
  auto& r = static_cast<ActionRecorder&>(batch.instances());
  EXPECT_EQ(r.seen_[0], -2.5f);
  EXPECT_EQ(r.seen_[1], 2.0f);
  EXPECT_EQ(r.seen_[2], 2.5f);
}

TEST(BatchEnv, AutoResetTouchesExactlyFinishedEnvs) {
  ThreadPool pool(2);
  BatchEnv batch(std::make_unique<Walker>(6), pool, BatchConfig{5, 4});
  batch.set_reward(&distance_kernel);
  batch.reset();
  auto& w = static_cast<Walker&>(batch.instances());
  // Envs 1 and 4 are pushed off the edge; the rest stand still.
  std::vector<float> actions = {0, 10, 0, 0, -10, 0};
  std::vector<int> before = w.resets_;
  batch.step(actions);
  for (int i = 0; i < 6; ++i) {
    bool expect_done = i == 1 || i == 4;
    EXPECT_EQ(batch.terminated()[i], expect_done) << i;
    EXPECT_EQ(batch.truncated()[i], 0) << i;
    EXPECT_EQ(w.resets_[i], before[i] + (expect_done ? 1 : 0)) << i;
  }
  // Actions are clamped to [-1, 1] (a push of 10 moves by 5, not 50).
  EXPECT_LT(std::fabs(batch.final_obs()[2 * 1]), 5.5f);
  EXPECT_EQ(batch.last_episode(1).length, 1);
  EXPECT_EQ(batch.last_episode(1).cause, kFirstEnvCause);
  EXPECT_EQ(batch.spec().cause_name(batch.last_episode(1).cause), "fell");
  // The obs of a finished env is the new episode's first obs; final_obs keeps the old one.
  EXPECT_EQ(batch.obs()[2 * 1], w.x_[1]);
  EXPECT_GT(std::fabs(batch.final_obs()[2 * 1]), 3.0f);
  EXPECT_EQ(batch.episode_length()[1], 0);
  EXPECT_EQ(batch.episode_length()[0], 1);
  EXPECT_EQ(batch.episodes_finished(), 2);
}

TEST(BatchEnv, TruncatesAtMaxEpisodeSteps) {
  ThreadPool pool(1);
  BatchEnv batch(std::make_unique<Walker>(3), pool, BatchConfig{1, 8});
  batch.set_reward(&constant_kernel);
  batch.reset();
  std::vector<float> zero(3, 0.0f);
  for (int s = 0; s < 6; ++s) {
    batch.step(zero);
    for (int i = 0; i < 3; ++i) ASSERT_FALSE(batch.done(i));
  }
  batch.step(zero);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(batch.truncated()[i]);
    EXPECT_FALSE(batch.terminated()[i]);
    EXPECT_EQ(batch.last_episode(i).length, 7);
    EXPECT_EQ(batch.last_episode(i).cause, kCauseTimeout);
    EXPECT_FLOAT_EQ(batch.last_episode(i).episode_return, 7 * 1.01f);
  }
}

TEST(BatchEnv, GroupsHaveTheirOwnKernelAndGoalRanges) {
  ThreadPool pool(2);
  BatchEnv batch(std::make_unique<Walker>(10), pool, BatchConfig{2, 3});
  GoalRanges far{{1.5f}, {2.0f}};
  batch.set_groups({{4, &constant_kernel, {}}, {6, &distance_kernel, far}});
  batch.reset();
  auto& w = static_cast<Walker&>(batch.instances());
  for (int i = 4; i < 10; ++i) EXPECT_GE(w.goal_[i], 1.5f);
  batch.step(std::vector<float>(10, 0.0f));
  for (int i = 0; i < 4; ++i) EXPECT_FLOAT_EQ(batch.reward()[i], 1.01f);
  for (int i = 4; i < 10; ++i)
    EXPECT_FLOAT_EQ(batch.reward()[i], -std::fabs(w.x_[i] - w.goal_[i]) + 0.01f);
  EXPECT_EQ(batch.group_of(3), 0);
  EXPECT_EQ(batch.group_of(4), 1);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no error";
}

TEST(BatchEnv, BadInputGetsClearErrors) {
  ThreadPool pool(1);
  BatchEnv batch(std::make_unique<Walker>(3), pool, BatchConfig{});
  batch.reset();
  EXPECT_EQ(error_of([&] { batch.step(std::vector<float>(2, 0.0f)); }),
            "BatchEnv::step: expected 3 x 1 = 3 actions, got 2");
  float nan = std::numeric_limits<float>::quiet_NaN();
  float inf = std::numeric_limits<float>::infinity();
  EXPECT_EQ(error_of([&] {
              batch.step(std::vector<float>{0, nan, 0});
            }),
            "BatchEnv::step: action 0 of env 1 is NaN");
  EXPECT_EQ(error_of([&] {
              batch.step(std::vector<float>{0, 0, -inf});
            }),
            "BatchEnv::step: action 0 of env 2 is infinite");
  EXPECT_EQ(batch.episode_length()[0], 0);  // nothing was stepped
  EXPECT_EQ(error_of([&] { BatchEnv b(std::make_unique<Walker>(0), pool, BatchConfig{}); }),
            "BatchEnv: num_envs must be >= 1 (got 0)");
  EXPECT_EQ(error_of([&] {
              batch.set_groups({{2, nullptr, {}}});
            }),
            "BatchEnv::set_groups: group sizes sum to 2, batch has 3 envs");
  EXPECT_EQ(error_of([&] {
              batch.set_groups({{3, nullptr, GoalRanges{{0, 1}, {1, 2}}}});
            }),
            "BatchEnv::set_groups: group 0 has 2 goal ranges, env 'walker' has 1");
}

std::vector<float> rollout(int threads, int block) {
  ThreadPool pool(threads);
  BatchEnv batch(std::make_unique<Walker>(37), pool, BatchConfig{11, block});
  batch.set_reward(&distance_kernel);
  batch.reset();
  Rng actions_rng(5, 0);
  std::vector<float> out, a(37);
  for (int s = 0; s < 40; ++s) {
    for (float& x : a) x = actions_rng.uniform(-1, 1);
    batch.step(a);
    out.insert(out.end(), batch.obs(), batch.obs() + 74);
    out.insert(out.end(), batch.reward(), batch.reward() + 37);
  }
  return out;
}

TEST(BatchEnv, BitwiseIdenticalForAnyThreadCountAndBlockSize) {
  std::vector<float> base = rollout(1, 8);
  EXPECT_EQ(base, rollout(2, 8));
  EXPECT_EQ(base, rollout(2, 1));
  EXPECT_EQ(base, rollout(2, 64));
}

// Kernels that fault the way generated code could: an integer division by zero (x86 traps) and
// a store through a null pointer. Not sanitised, so that the fault itself is what happens.
volatile int g_zero = 0;
float* volatile g_null = nullptr;

__attribute__((no_sanitize("undefined", "address"))) void dividing_kernel(const float* const*,
                                                                          int64_t b, int64_t e,
                                                                          float* r) {
  for (int64_t i = b; i < e; ++i) r[i] = static_cast<float>(7 / g_zero);
}
__attribute__((no_sanitize("undefined", "address"))) void null_store_kernel(const float* const*,
                                                                            int64_t b, int64_t e,
                                                                            float*) {
  for (int64_t i = b; i < e; ++i) g_null[i] = 1.0f;
}
// Faults only on envs >= 10 (say, a state band the compile-time probe never drew).
__attribute__((no_sanitize("undefined", "address"))) void banded_kernel(const float* const* c,
                                                                        int64_t b, int64_t e,
                                                                        float* r) {
  for (int64_t i = b; i < e; ++i) r[i] = i >= 10 ? static_cast<float>(7 / g_zero) : c[0][i];
}

TEST(KernelGuard, AFaultComesBackAsItsSignalAndEveryThreadGoesOn) {
  std::vector<float> reward(4, -1.0f);
  EXPECT_EQ(call_guarded(&constant_kernel, nullptr, 0, 4, reward.data()), 0);
  EXPECT_EQ(reward, std::vector<float>(4, 1.0f));
  EXPECT_EQ(call_guarded(&dividing_kernel, nullptr, 0, 4, reward.data()), SIGFPE);
  EXPECT_EQ(call_guarded(&null_store_kernel, nullptr, 0, 4, reward.data()), SIGSEGV);
  // Many faults on several threads at once: each comes back to its own caller.
  ThreadPool pool(2);
  std::vector<int> signals(4000, -1);
  pool.parallel_for(4000, 7, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      float r[1];
      GuardedKernelFn fn = i % 3 == 0   ? &constant_kernel
                           : i % 3 == 1 ? &dividing_kernel
                                        : &null_store_kernel;
      signals[i] = call_guarded(fn, nullptr, 0, 1, r);
    }
  });
  for (int i = 0; i < 4000; ++i)
    ASSERT_EQ(signals[i], i % 3 == 0 ? 0 : i % 3 == 1 ? SIGFPE : SIGSEGV) << i;
  EXPECT_EQ(describe_fault_signal(SIGFPE),
            "SIGFPE (arithmetic fault, e.g. integer division by zero)");
  EXPECT_EQ(describe_fault_signal(SIGSEGV), "SIGSEGV (invalid memory access)");
  EXPECT_EQ(describe_fault_signal(SIGUSR1), "signal " + std::to_string(SIGUSR1));
}

// Outside a guarded call a fault is what it was without the guard: the process dies of it.
TEST(KernelGuard, AFaultOutsideAGuardedCallStillKillsTheProcess) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  std::vector<float> reward(1);
  ASSERT_EQ(call_guarded(&dividing_kernel, nullptr, 0, 1, reward.data()), SIGFPE);
#if defined(__SANITIZE_ADDRESS__)
  // Under scripts/test --sanitize the handler before ours is AddressSanitizer's: it reports
  // and exits 1, exactly as it would without the guard.
  EXPECT_EXIT(dividing_kernel(nullptr, 0, 1, reward.data()), testing::ExitedWithCode(1),
              "AddressSanitizer: FPE");
  EXPECT_EXIT(raise(SIGSEGV), testing::ExitedWithCode(1), "AddressSanitizer: SEGV");
#else
  EXPECT_EXIT(dividing_kernel(nullptr, 0, 1, reward.data()), testing::KilledBySignal(SIGFPE), "");
  EXPECT_EXIT(raise(SIGSEGV), testing::KilledBySignal(SIGSEGV), "");
#endif
}

TEST(BatchEnv, AGroupWhoseKernelFaultsIsNamedAndTheBatchSurvives) {
  for (int threads : {1, 2}) {
    ThreadPool pool(threads);
    BatchEnv batch(std::make_unique<Walker>(16), pool, BatchConfig{1, 3});
    batch.set_groups({EnvGroup{8, &constant_kernel, {}}, EnvGroup{8, &banded_kernel, {}}});
    batch.reset();
    std::vector<float> zero(16, 0.0f);
    try {
      batch.step(zero);
      FAIL();
    } catch (const RewardKernelFault& f) {
      // Blocks of 3: envs [9, 12) is the first block to reach env 10.
      EXPECT_STREQ(f.what(),
                   "reward kernel of env group 1 stopped with SIGFPE (arithmetic fault, e.g. "
                   "integer division by zero) on envs [9, 12)");
      EXPECT_EQ(f.group, 1);
      EXPECT_EQ(f.signal, SIGFPE);
    }
    batch.set_groups({EnvGroup{16, &constant_kernel, {}}});
    batch.reset();
    batch.step(zero);
    EXPECT_EQ(batch.reward()[15], 1.01f);
  }
}

}  // namespace
}  // namespace curricullm
