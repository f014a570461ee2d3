// Mlp forward/backward against finite differences, Adam against hand-computed steps, gradient
// clipping, the observation normaliser.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "learners/mlp.h"

namespace curricullm {
namespace {

// Loss = sum_j sum_k c_kj * y_kj with fixed random c, so dLoss/dy = c.
double loss_of(const Mlp& mlp, const FloatBuffer& params, const std::vector<float>& x, int batch,
               const std::vector<float>& c) {
  MlpWorkspace ws;
  ws.resize(mlp, batch);
  const float* y = mlp_forward(mlp, params.data(), x.data(), batch, ws);
  double l = 0;
  for (size_t k = 0; k < c.size(); ++k) l += static_cast<double>(c[k]) * y[k];
  return l;
}

void check_gradients(Activation act) {
  Mlp mlp({5, 7, 6, 3}, act);
  Rng rng(11, 0);
  FloatBuffer params(mlp.num_params());
  mlp.init(params.data(), rng);
  const int batch = 4;
  std::vector<float> x(5 * batch), c(3 * batch);
  for (float& v : x) v = rng.uniform(-2, 2);
  for (float& v : c) v = rng.uniform(-1, 1);
  MlpWorkspace ws;
  ws.resize(mlp, batch);
  mlp_forward(mlp, params.data(), x.data(), batch, ws);
  FloatBuffer grads(mlp.num_params(), 0.0f);
  std::vector<float> dx(5 * batch);
  mlp_backward(mlp, params.data(), x.data(), c.data(), batch, ws, grads.data(), dx.data());
  const double h = 1e-3;
  for (size_t p = 0; p < params.size(); ++p) {
    FloatBuffer plus = params, minus = params;
    plus[p] += h, minus[p] -= h;
    double fd = (loss_of(mlp, plus, x, batch, c) - loss_of(mlp, minus, x, batch, c)) / (2 * h);
    ASSERT_NEAR(grads[p], fd, 2e-3 * (1 + std::fabs(fd))) << activation_name(act) << " param " << p;
  }
  for (size_t i = 0; i < x.size(); ++i) {
    std::vector<float> plus = x, minus = x;
    plus[i] += h, minus[i] -= h;
    double fd =
        (loss_of(mlp, params, plus, batch, c) - loss_of(mlp, params, minus, batch, c)) / (2 * h);
    ASSERT_NEAR(dx[i], fd, 2e-3 * (1 + std::fabs(fd))) << activation_name(act) << " input " << i;
  }
}

TEST(Mlp, BackwardMatchesFiniteDifferencesElu) {
  check_gradients(Activation::kElu);
}
TEST(Mlp, BackwardMatchesFiniteDifferencesRelu) {
  check_gradients(Activation::kRelu);
}
TEST(Mlp, BackwardMatchesFiniteDifferencesTanh) {
  check_gradients(Activation::kTanh);
}

TEST(Mlp, ForwardMatchesHandComputedSmallNet) {
  Mlp mlp({2, 2, 1}, Activation::kElu);
  ASSERT_EQ(mlp.num_params(), 2u * 2 + 2 + 2 + 1);
  // W0 = [[1, -1], [0.5, 2]] (column-major), b0 = [0, -3], W1 = [1, 2], b1 = 0.5
  FloatBuffer p = {1.0f, 0.5f, -1.0f, 2.0f, 0.0f, -3.0f, 1.0f, 2.0f, 0.5f};
  std::vector<float> x = {1.0f, 2.0f};
  MlpWorkspace ws;
  ws.resize(mlp, 1);
  const float* y = mlp_forward(mlp, p.data(), x.data(), 1, ws);
  // h = elu([1 - 2, 0.5 + 4 - 3]) = [exp(-1) - 1, 1.5]; y = h0 + 2 h1 + 0.5
  EXPECT_NEAR(y[0], (std::exp(-1.0) - 1) + 3.0 + 0.5, 1e-6);
}

TEST(Mlp, ChunkedBackwardAccumulatesLikeOneBatch) {
  Mlp mlp({4, 16, 2}, Activation::kTanh);
  Rng rng(3, 0);
  FloatBuffer params(mlp.num_params());
  mlp.init(params.data(), rng);
  std::vector<float> x(4 * 8), d(2 * 8);
  for (float& v : x) v = rng.normal();
  for (float& v : d) v = rng.normal();
  MlpWorkspace ws;
  ws.resize(mlp, 8);
  FloatBuffer whole(mlp.num_params(), 0.0f), chunks(mlp.num_params(), 0.0f);
  mlp_forward(mlp, params.data(), x.data(), 8, ws);
  mlp_backward(mlp, params.data(), x.data(), d.data(), 8, ws, whole.data(), nullptr);
  for (int c = 0; c < 8; c += 4) {
    mlp_forward(mlp, params.data(), x.data() + c * 4, 4, ws);
    mlp_backward(mlp, params.data(), x.data() + c * 4, d.data() + c * 2, 4, ws, chunks.data(),
                 nullptr);
  }
  for (size_t k = 0; k < whole.size(); ++k) EXPECT_NEAR(whole[k], chunks[k], 1e-5) << k;
}

TEST(Mlp, RejectsBadShapesAndOversizedBatches) {
  EXPECT_THROW(Mlp({3}, Activation::kElu), std::invalid_argument);
  EXPECT_THROW(Mlp({3, 0, 1}, Activation::kElu), std::invalid_argument);
  EXPECT_THROW(parse_activation("gelu"), std::invalid_argument);
  Mlp mlp({2, 3, 1}, Activation::kRelu);
  MlpWorkspace ws;
  ws.resize(mlp, 2);
  FloatBuffer p(mlp.num_params(), 0.0f);
  std::vector<float> x(2 * 3, 0.0f);
  EXPECT_THROW(mlp_forward(mlp, p.data(), x.data(), 3, ws), std::invalid_argument);
  EXPECT_EQ(mlp.describe(), "[2, 3, 1] relu");
}

TEST(Adam, MatchesPyTorchFirstTwoSteps) {
  // PyTorch: p=1, g=0.5, lr 0.1 -> step 1: p = 1 - 0.1 * 1 = 0.9 (m/sqrt(v) = 1 after
  // bias correction); step 2 with g = -0.25: m = 0.9*0.05 - 0.025 = 0.02, v = ...
  float p = 1.0f;
  AdamState s;
  s.resize(1);
  float g = 0.5f;
  adam_step(&p, &g, 1, 0.1f, AdamConfig{}, s);
  EXPECT_NEAR(p, 0.9f, 1e-6);
  g = -0.25f;
  adam_step(&p, &g, 1, 0.1f, AdamConfig{}, s);
  double m = 0.9 * 0.05 + 0.1 * -0.25, v = 0.999 * 0.00025 + 0.001 * 0.0625;
  double expected = 0.9 - 0.1 / (1 - 0.81) * m / (std::sqrt(v) / std::sqrt(1 - 0.998001) + 1e-8);
  EXPECT_NEAR(p, expected, 1e-6);
  EXPECT_EQ(s.step, 2);
}

// A moment that decays into the subnormal range becomes exactly 0 (its parameter then stops
// moving), while a parameter with a live gradient in the same block takes PyTorch's step bit for
// bit (float arithmetic as adam_step's).
TEST(Adam, FlushesSubnormalMomentsToZeroAndLeavesTheRest) {
  const float tiny = std::numeric_limits<float>::min();
  float p[2] = {1.0f, 1.0f}, g[2] = {0.0f, 0.5f};
  AdamState s;
  s.resize(2);
  s.m[0] = 4 * tiny, s.v[0] = 4 * tiny;  // decays by 0.9 (m) and 0.999 (v) per step
  s.step = 10;
  float m1 = 0.0f, v1 = 0.0f, p1 = 1.0f;
  for (int step = 11; step <= 30; ++step) {
    adam_step(p, g, 2, 1e-3f, AdamConfig{}, s);
    EXPECT_TRUE(s.m[0] == 0.0f || s.m[0] >= tiny) << step;
    EXPECT_TRUE(s.v[0] == 0.0f || s.v[0] >= tiny) << step;
    m1 = 0.9f * m1 + 0.1f * g[1];
    v1 = 0.999f * v1 + 0.001f * g[1] * g[1];
    const float size = static_cast<float>(1e-3 / (1.0 - std::pow(0.9, step)));
    const float inv = static_cast<float>(1.0 / std::sqrt(1.0 - std::pow(0.999, step)));
    p1 -= size * m1 / (std::sqrt(v1) * inv + 1e-8f);
    EXPECT_EQ(p[1], p1) << step;
  }
  EXPECT_EQ(s.m[0], 0.0f);  // 4 x 0.9^k fell below 1 within the 20 steps
  float v0 = 4 * tiny;      // v decays slower and stays normal: plain Adam arithmetic
  for (int k = 0; k < 20; ++k) v0 = 0.999f * v0 + 0.001f * 0.0f * 0.0f;
  EXPECT_GT(v0, tiny);
  EXPECT_EQ(s.v[0], v0);
}

TEST(GradClip, ScalesToMaxNormOnlyWhenAbove) {
  float g[2] = {3.0f, 4.0f};
  EXPECT_DOUBLE_EQ(clip_grad_norm(g, 2, 1.0), 5.0);
  EXPECT_NEAR(g[0], 0.6f, 1e-6);
  EXPECT_NEAR(g[1], 0.8f, 1e-6);
  float h[2] = {0.3f, 0.4f};
  clip_grad_norm(h, 2, 1.0);
  EXPECT_FLOAT_EQ(h[0], 0.3f);
}

TEST(ObsNormalizer, MergedBatchesEqualOnePass) {
  ObsNormalizer a, b;
  a.init(2, true);
  b.init(2, true);
  std::vector<float> rows = {1, 10, 2, 20, 3, 30, 4, 40, 5, 50};
  a.update(rows.data(), 5, 2);
  b.update(rows.data(), 2, 2);
  b.update(rows.data() + 4, 3, 2);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(a.mean[k], b.mean[k], 1e-12);
    EXPECT_NEAR(a.m2[k], b.m2[k], 1e-9);
  }
  EXPECT_NEAR(a.mean[0], 3.0, 1e-12);
  float out[2];
  float x[2] = {5, 50};
  a.normalize(x, 1, 2, out);
  EXPECT_NEAR(out[0], 2.0 / (std::sqrt(2.0) + 1e-2), 1e-5);  // var 2 (population)
  ObsNormalizer off;
  off.init(2, false);
  off.normalize(x, 1, 2, out);
  EXPECT_EQ(out[1], 50.0f);
}

}  // namespace
}  // namespace curricullm
