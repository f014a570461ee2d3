// core/cluster.h on one rank: the fixed-point sums that make data-parallel gradients exact, and
// the collectives' one-rank behaviour (the MPI paths run in apps_mpi_test under mpirun).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/cluster.h"
#include "core/rng.h"

namespace curricullm {
namespace {

std::vector<float> random_values(uint64_t stream, size_t n) {
  Rng rng(11, stream);
  std::vector<float> v(n);
  for (float& x : v) x = rng.normal() * std::pow(10.0f, static_cast<float>(rng.below(9)) - 6);
  return v;
}

// Integer sums do not depend on the order of the terms (float sums do).
TEST(FixedPoint, SumsAreTheSameBitsInAnyOrder) {
  const size_t n = 1000;
  std::vector<std::vector<float>> parts = {random_values(1, n), random_values(2, n),
                                           random_values(3, n)};
  std::vector<int64_t> forward(n + 1, 0), backward(n + 1, 0);
  for (int p = 0; p < 3; ++p) add_fixed_point(parts[p].data(), n, forward.data());
  for (int p = 2; p >= 0; --p) add_fixed_point(parts[p].data(), n, backward.data());
  EXPECT_EQ(forward, backward);
  std::vector<float> sum(n);
  from_fixed_point(forward.data(), n, sum.data());
  for (size_t k = 0; k < n; ++k) {
    const double exact = double(parts[0][k]) + double(parts[1][k]) + double(parts[2][k]);
    // Each term is off by at most half a step of 2^-36; the float conversion adds its ulp.
    EXPECT_NEAR(sum[k], exact, 3 * 0.5 / kFixedPointScale + 1e-7 * std::fabs(exact)) << k;
  }
}

TEST(FixedPoint, LargeTermsSaturateAndNonFiniteOnesPoisonTheSum) {
  const float big[3] = {1e9f, -1e9f, 3.0f};
  std::vector<int64_t> sum(4, 0);
  add_fixed_point(big, 3, sum.data());
  std::vector<float> out(3);
  from_fixed_point(sum.data(), 3, out.data());
  EXPECT_EQ(out[0], 262144.0f);
  EXPECT_EQ(out[1], -262144.0f);
  EXPECT_EQ(out[2], 3.0f);
  const float bad[3] = {1.0f, std::nanf(""), INFINITY};
  add_fixed_point(bad, 3, sum.data());
  EXPECT_EQ(sum[3], 2);
  from_fixed_point(sum.data(), 3, out.data());
  for (float v : out) EXPECT_TRUE(std::isnan(v));
}

TEST(Cluster, OneRankCollectivesAreTheIdentity) {
  EXPECT_EQ(cluster_rank(), 0);
  EXPECT_EQ(cluster_size(), 1);
  EXPECT_TRUE(cluster_root());
  std::vector<int64_t> data = {1, -2, 3};
  allreduce_fixed_point(data.data(), data.size());
  EXPECT_EQ(data, (std::vector<int64_t>{1, -2, 3}));
  const double mine[2] = {0.5, -1.5};
  std::vector<double> all;
  allgather(mine, 2, all);
  EXPECT_EQ(all, (std::vector<double>{0.5, -1.5}));
  EXPECT_EQ(allreduce_max(2.5), 2.5);
  std::string bytes = "abc";
  broadcast(bytes);
  EXPECT_EQ(bytes, "abc");
  EXPECT_EQ(gather("xyz"), (std::vector<std::string>{"xyz"}));
  barrier();
  cluster_abort(3);  // one rank: returns
}

// One rank: a group of 1 is the identity too; other group sizes do not divide 1 rank; scopes do
// not nest; the world stays the whole job's.
TEST(Cluster, GroupScopesOnOneRank) {
  {
    ClusterGroupScope group(1);
    EXPECT_EQ(cluster_rank(), 0);
    EXPECT_EQ(cluster_size(), 1);
    EXPECT_EQ(cluster_world_size(), 1);
    EXPECT_EQ(allreduce_max(1.5), 1.5);
    EXPECT_THROW(ClusterGroupScope nested(1), std::logic_error);
  }
  try {
    ClusterGroupScope group(2);
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "ClusterGroupScope: 2 ranks per group do not divide the job's 1 ranks");
  }
  ClusterGroupScope again(1);  // the failed one left no scope behind
  EXPECT_EQ(cluster_world_rank(), 0);
}

}  // namespace
}  // namespace curricullm
