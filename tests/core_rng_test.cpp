#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "core/rng.h"
#include "core/thread_pool.h"

namespace curricullm {
namespace {

TEST(Philox, KnownAnswer) {
  // Random123's published known-answer vector for philox4x32_10, key (0, 0), counter 0.
  auto r = philox4x32(0, 0, 0, 0, 0);
  EXPECT_EQ(r[0], 0x6627e8d5u);
  EXPECT_EQ(r[1], 0xe169c58du);
  EXPECT_EQ(r[2], 0xbc57ac4cu);
  EXPECT_EQ(r[3], 0x9b00dbd8u);
}

TEST(Rng, StreamsAreDistinctAndReproducible) {
  Rng a(42, 0), b(42, 1), a2(42, 0), c(43, 0);
  std::set<uint32_t> first;
  for (Rng* r : {&a, &b, &c}) first.insert(r->next_u32());
  EXPECT_EQ(first.size(), 3u);
  a = Rng(42, 0);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.next_u32(), a2.next_u32());
}

TEST(Rng, StateRoundTripContinuesTheStream) {
  Rng a(7, 3);
  for (int i = 0; i < 5; ++i) a.next_u32();  // mid-block
  Rng b(a.state());
  for (int i = 0; i < 100; ++i) ASSERT_EQ(a.next_u32(), b.next_u32());
}

TEST(Rng, UniformAndNormalMoments) {
  Rng r(1, 0);
  double sum = 0, sum2 = 0, nsum = 0, nsum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    float u = r.uniform();
    ASSERT_GE(u, 0.0f);
    ASSERT_LT(u, 1.0f);
    sum += u, sum2 += u * u;
    float z = r.normal();
    nsum += z, nsum2 += z * z;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.005);
  EXPECT_NEAR(sum2 / n - (sum / n) * (sum / n), 1.0 / 12, 0.002);
  EXPECT_NEAR(nsum / n, 0.0, 0.01);
  EXPECT_NEAR(nsum2 / n, 1.0, 0.02);
}

// Per-env streams drawn inside parallel blocks give the same numbers for any thread count.
std::vector<uint32_t> draws(int threads, int grain) {
  const int envs = 257;
  std::vector<Rng> rngs;
  for (int i = 0; i < envs; ++i) rngs.emplace_back(9, i);
  std::vector<uint32_t> out(envs * 10);
  ThreadPool pool(threads);
  for (int step = 0; step < 10; ++step)
    pool.parallel_for(envs, grain, [&](int64_t b, int64_t e) {
      for (int64_t i = b; i < e; ++i) out[i * 10 + step] = rngs[i].next_u32();
    });
  return out;
}

TEST(Rng, IndependentOfThreadCountAndGrain) {
  auto base = draws(1, 1);
  EXPECT_EQ(base, draws(2, 1));
  EXPECT_EQ(base, draws(2, 64));
  EXPECT_EQ(base, draws(2, 300));
}

}  // namespace
}  // namespace curricullm
