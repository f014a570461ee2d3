// bfloat16 products (learners/matmul_bf16.h), each kernel (AMX, AVX512-BF16) where it runs:
// accuracy against a double reference for every operand layout the MLPs use, determinism under
// column splits; the Mlp, PPO and SAC paths on the default kernel; and the errors where a kernel,
// or both, cannot run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "core/batch_env.h"
#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "learners/matmul_bf16.h"
#include "learners/mlp.h"
#include "learners/pendulum_solve.h"
#include "learners/ppo.h"
#include "robots/pendulum.h"
#include "robots/registry.h"
#include "tests/support/pendulum_ppo.h"
#include "tests/support/point_reach_sac.h"
#include "tests/support/same_bits.h"

namespace curricullm {
namespace {

struct Operands {
  int m, n, k;
  std::vector<float> a, b;  // op(A) as (m x k) and op(B) as (k x n), both column-major
};

Operands random_operands(int m, int n, int k, uint64_t seed) {
  Rng rng(seed, 0);
  Operands o{m, n, k, std::vector<float>(static_cast<size_t>(m) * k),
             std::vector<float>(static_cast<size_t>(k) * n)};
  for (float& v : o.a) v = rng.normal();
  for (float& v : o.b) v = rng.normal();
  return o;
}

// Every entry within 2^-7 of sum_j |a_rj b_jc| of the exact product (bf16 rounding of both
// inputs: relative 2^-9 each), plus `start` when accumulating.
void expect_close_to_exact(const Operands& o, const std::vector<float>& c, float start) {
  for (int col = 0; col < o.n; ++col)
    for (int r = 0; r < o.m; ++r) {
      double exact = start, scale = 0;
      for (int j = 0; j < o.k; ++j) {
        const double p = static_cast<double>(o.a[r + static_cast<size_t>(j) * o.m]) *
                         o.b[j + static_cast<size_t>(col) * o.k];
        exact += p, scale += std::fabs(p);
      }
      ASSERT_NEAR(c[r + static_cast<size_t>(col) * o.m], exact, scale / 128 + 1e-6)
          << "entry (" << r << ", " << col << ") of " << o.m << " x " << o.n << " x " << o.k;
    }
}

class MatmulBf16Kernel : public testing::TestWithParam<Bf16Kernel> {
 protected:
  // False (after checking the refusal's text) where this process cannot run the kernel.
  bool runs_here() {
    const Bf16Kernel kernel = GetParam();
    if (bf16_kernel_available(kernel)) {
      EXPECT_EQ(bf16_kernel_unavailable_reason(kernel), "");
      return true;
    }
    EXPECT_FALSE(bf16_kernel_unavailable_reason(kernel).empty());
    try {
      float x = 1;
      matmul_bf16(kernel, 1, 1, 1, &x, 1, 1, &x, 1, 1, &x, 1, false);
      ADD_FAILURE() << "matmul_bf16 ran on an unavailable kernel";
    } catch (const std::logic_error& e) {
      EXPECT_EQ(std::string(e.what()), std::string("matmul_bf16 (") + bf16_kernel_name(kernel) +
                                           "): " + bf16_kernel_unavailable_reason(kernel));
    }
    return false;
  }
  std::string unavailable() const {
    return std::string(bf16_kernel_name(GetParam())) +
           " cannot run here (its refusal checked): " + bf16_kernel_unavailable_reason(GetParam());
  }
};

TEST_P(MatmulBf16Kernel, EveryLayoutIsTheProductToBfloat16Precision) {
  if (!runs_here()) GTEST_SKIP() << unavailable();
  const Bf16Kernel kernel = GetParam();
  // Shapes of the MLPs (29/45 inputs, 128 hidden, 1/8/12 outputs, odd batch chunks, a weight
  // gradient over a 512-sample chunk) and edges.
  const int shapes[][3] = {{128, 40, 29}, {12, 37, 128}, {1, 64, 128}, {128, 45, 300},
                           {45, 33, 128}, {1, 1, 1},     {33, 17, 65}, {128, 128, 512},
                           {8, 100, 128}, {70, 9, 3}};
  uint64_t seed = 1;
  for (const auto& s : shapes) {
    Operands o = random_operands(s[0], s[1], s[2], seed++);
    const int m = o.m, n = o.n, k = o.k;
    // The same op(A), op(B) stored plain and transposed: A as stored (m x k) or as its
    // transpose (k x m); B likewise.
    std::vector<float> at(o.a.size()), bt(o.b.size());
    for (int r = 0; r < m; ++r)
      for (int j = 0; j < k; ++j) at[j + static_cast<size_t>(r) * k] = o.a[r + size_t(j) * m];
    for (int j = 0; j < k; ++j)
      for (int c = 0; c < n; ++c) bt[c + static_cast<size_t>(j) * n] = o.b[j + size_t(c) * k];
    std::vector<float> reference;
    for (int layout = 0; layout < 4; ++layout) {
      const bool ta = layout & 1, tb = layout & 2;
      std::vector<float> c(static_cast<size_t>(m) * n, 7.0f);
      matmul_bf16(kernel, m, n, k, ta ? at.data() : o.a.data(), ta ? k : 1, ta ? 1 : m,
                  tb ? bt.data() : o.b.data(), tb ? n : 1, tb ? 1 : k, c.data(), m, false);
      expect_close_to_exact(o, c, 0.0f);
      if (layout == 0) reference = c;
      // The layout changes only where the operands are read from: the same bits.
      ASSERT_EQ(std::memcmp(c.data(), reference.data(), sizeof(float) * c.size()), 0)
          << "layout " << layout;
    }
    // Neither stride 1 (the gather path): every other entry of a twice-as-large array.
    std::vector<float> sparse_b(2 * o.b.size());
    for (size_t e = 0; e < o.b.size(); ++e) sparse_b[2 * e] = o.b[e];
    std::vector<float> c(static_cast<size_t>(m) * n);
    matmul_bf16(kernel, m, n, k, o.a.data(), 1, m, sparse_b.data(), 2, 2 * k, c.data(), m, false);
    ASSERT_EQ(std::memcmp(c.data(), reference.data(), sizeof(float) * c.size()), 0) << "strided";
    // C inside a larger array (ldc > m): the rows between stay as they were.
    const int ldc = m + 3;
    std::vector<float> wide(static_cast<size_t>(ldc) * n, -2.0f);
    matmul_bf16(kernel, m, n, k, o.a.data(), 1, m, o.b.data(), 1, k, wide.data(), ldc, false);
    for (int col = 0; col < n; ++col)
      for (int r = 0; r < ldc; ++r) {
        const float got = wide[r + static_cast<size_t>(col) * ldc];
        if (r < m)
          ASSERT_EQ(got, reference[r + static_cast<size_t>(col) * m]) << r << ", " << col;
        else
          ASSERT_EQ(got, -2.0f) << "padding row " << r << " of column " << col;
      }
    std::vector<float> acc(static_cast<size_t>(m) * n, 0.5f);
    matmul_bf16(kernel, m, n, k, o.a.data(), 1, m, o.b.data(), 1, k, acc.data(), m, true);
    expect_close_to_exact(o, acc, 0.5f);
  }
}

TEST_P(MatmulBf16Kernel, ColumnsDoNotDependOnHowTheBatchIsSplit) {
  if (!runs_here()) GTEST_SKIP() << unavailable();
  const Bf16Kernel kernel = GetParam();
  Operands o = random_operands(128, 100, 45, 9);
  std::vector<float> whole(128 * 100), parts(128 * 100);
  matmul_bf16(kernel, 128, 100, 45, o.a.data(), 1, 128, o.b.data(), 1, 45, whole.data(), 128,
              false);
  matmul_bf16(kernel, 128, 37, 45, o.a.data(), 1, 128, o.b.data(), 1, 45, parts.data(), 128, false);
  matmul_bf16(kernel, 128, 63, 45, o.a.data(), 1, 128, o.b.data() + 37 * 45, 1, 45,
              parts.data() + 37 * 128, 128, false);
  EXPECT_EQ(std::memcmp(whole.data(), parts.data(), sizeof(float) * whole.size()), 0);
}

INSTANTIATE_TEST_SUITE_P(Kernels, MatmulBf16Kernel,
                         testing::Values(Bf16Kernel::kAmx, Bf16Kernel::kAvx512),
                         [](const testing::TestParamInfo<Bf16Kernel>& info) {
                           return std::string(info.param == Bf16Kernel::kAmx ? "Amx" : "Avx512");
                         });

// The default kernel is AMX where it runs, else AVX512-BF16; with neither, the reason names both.
TEST(MatmulBf16, TheDefaultKernelIsAmxFirstAndTheReasonNamesBoth) {
  const bool amx = bf16_kernel_available(Bf16Kernel::kAmx),
             avx512 = bf16_kernel_available(Bf16Kernel::kAvx512);
  EXPECT_EQ(bf16_available(), amx || avx512);
  EXPECT_STREQ(bf16_kernel_name(Bf16Kernel::kAmx), "amx");
  EXPECT_STREQ(bf16_kernel_name(Bf16Kernel::kAvx512), "avx512-bf16");
  if (amx || avx512) {
    EXPECT_EQ(bf16_unavailable_reason(), "");
    EXPECT_EQ(bf16_kernel(), amx ? Bf16Kernel::kAmx : Bf16Kernel::kAvx512);
    return;
  }
  EXPECT_EQ(bf16_unavailable_reason(),
            "this CPU has neither AMX-BF16 (Intel Xeon 4th generation and later) nor AVX512-BF16 "
            "(AMD Zen 4 and later, Intel Cooper Lake)");
  try {
    bf16_kernel();
    FAIL() << "bf16_kernel() returned without a kernel";
  } catch (const std::logic_error& e) {
    EXPECT_EQ(std::string(e.what()), "matmul_bf16: " + bf16_unavailable_reason());
  }
}

TEST(MatmulBf16, MlpForwardAndBackwardFollowTheFloat32Network) {
  Mlp plain({45, 128, 128, 12}, Activation::kElu), fast = plain;
  if (!bf16_available()) {
    try {
      fast.set_bf16(true);
      FAIL() << "set_bf16 accepted a CPU without bf16 products";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), "bf16 matrix products: " + bf16_unavailable_reason());
    }
    return;
  }
  fast.set_bf16(true);
  EXPECT_TRUE(fast.bf16());
  EXPECT_EQ(fast.describe(), plain.describe());  // a speed setting, not the architecture
  Rng rng(3, 0);
  FloatBuffer params(plain.num_params());
  plain.init(params.data(), rng);
  const int batch = 200;
  std::vector<float> x(45 * batch), dout(12 * batch);
  for (float& v : x) v = rng.normal();
  for (float& v : dout) v = rng.uniform(-1, 1);
  MlpWorkspace ws_plain, ws_fast;
  ws_plain.resize(plain, batch), ws_fast.resize(fast, batch);
  const float* y_plain = mlp_forward(plain, params.data(), x.data(), batch, ws_plain);
  const float* y_fast = mlp_forward(fast, params.data(), x.data(), batch, ws_fast);
  double diff = 0, norm = 0;
  for (int k = 0; k < 12 * batch; ++k)
    diff += std::pow(y_fast[k] - y_plain[k], 2), norm += std::pow(y_plain[k], 2);
  EXPECT_LT(std::sqrt(diff / norm), 1e-2);
  EXPECT_GT(diff, 0.0);  // it did take the other path
  FloatBuffer g_plain(plain.num_params(), 0.0f), g_fast(plain.num_params(), 0.0f);
  std::vector<float> dx_plain(45 * batch), dx_fast(45 * batch);
  mlp_backward(plain, params.data(), x.data(), dout.data(), batch, ws_plain, g_plain.data(),
               dx_plain.data());
  mlp_backward(fast, params.data(), x.data(), dout.data(), batch, ws_fast, g_fast.data(),
               dx_fast.data());
  auto relative = [](const float* a, const float* b, size_t n) {
    double d = 0, s = 0;
    for (size_t k = 0; k < n; ++k) d += std::pow(a[k] - b[k], 2), s += std::pow(b[k], 2);
    return std::sqrt(d / s);
  };
  EXPECT_LT(relative(g_fast.data(), g_plain.data(), g_plain.size()), 2e-2);
  EXPECT_LT(relative(dx_fast.data(), dx_plain.data(), dx_plain.size()), 2e-2);
}

// With bf16 products in the rollout and in the update alike, the first minibatch still sees
// the rollout's own policy exactly, the run is the same for any thread count, and it learns.
TEST(MatmulBf16, PpoKeepsRatioOneIsDeterministicAndLearnsPendulum) {
  using namespace test_support;
  if (!bf16_available()) {  // then the learner refuses the option, saying why
    ThreadPool pool(1);
    BatchEnv batch(make_env("pendulum", 4), pool, BatchConfig{5, 4});
    PpoConfig cfg = pendulum_ppo_config();
    cfg.bf16 = true;
    try {
      make_group_learners(batch, {Algo::kPpo, cfg, {}}, 3);
      FAIL() << "bf16 accepted without bf16 products";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), "bf16 matrix products: " + bf16_unavailable_reason());
    }
    return;
  }
  auto run = [](int threads, std::vector<double>* rewards) {
    ThreadPool pool(threads);
    BatchEnv batch(make_env("pendulum", kPendulumEnvs), pool, BatchConfig{5, 16});
    batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
    PpoConfig cfg = pendulum_ppo_config();
    cfg.bf16 = true;
    GroupTrainer trainer(batch, make_group_learners(batch, {Algo::kPpo, cfg, {}}, 3));
    auto& ppo = static_cast<PpoLearner&>(trainer.learner(0));
    const int updates = rewards ? kPendulumUpdates : 3;
    trainer.train(int64_t{kPendulumEnvs} * cfg.steps_per_env * updates, [&](const GroupMetrics& m) {
      EXPECT_EQ(ppo.first_minibatch_max_abs_log_ratio(), 0.0);
      EXPECT_EQ(ppo.first_minibatch_kl(), 0.0);
      if (rewards) rewards->push_back(m.mean_step_reward);
      return true;
    });
    return ppo.params();
  };
  FloatBuffer one = run(1, nullptr), two = run(2, nullptr);
  ASSERT_EQ(one.size(), two.size());
  EXPECT_EQ(std::memcmp(one.data(), two.data(), sizeof(float) * one.size()), 0);
  std::vector<double> r;
  run(2, &r);
  expect_learned(r);
}

// SAC with bf16 products (acting, both critics, the targets, every gradient step): the same bits
// on 1 and 2 threads (the critics' passes run as two tasks), not float32's, and it still solves
// Pendulum-v1 within the float32 test's 20k env steps.
TEST(MatmulBf16, SacIsDeterministicAndSolvesPendulum) {
  SacConfig cfg = SacConfig::pendulum();
  cfg.bf16 = true;
  if (!bf16_available()) {
    try {
      SacLearner sac(pendulum_spec(), 0, 1, cfg, 1, 0);
      FAIL() << "bf16 accepted without bf16 products";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), "bf16 matrix products: " + bf16_unavailable_reason());
    }
    return;
  }
  test_support::expect_same_bits_and_not(test_support::point_reach_sac(1, 1, true),
                                         test_support::point_reach_sac(1, 2, true),
                                         test_support::point_reach_sac(1, 1, false));
  PendulumSolve s = solve_pendulum(cfg, 1, 20000);
  ASSERT_TRUE(s.solved) << "last mean return "
                        << (s.evals.empty() ? 0.0 : s.evals.back().mean_return);
  EXPECT_LT(s.evals.front().mean_return, -500.0);
}

}  // namespace
}  // namespace curricullm
