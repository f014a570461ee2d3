// Test helper for the data-parallel learners' decomposition tests: two runs that must agree bit
// for bit (other thread counts) and a third that must not (the plain learner). Header-only
// (gtest assertions), shared by learners_ppo_test, learners_sac_test and learners_matmul_bf16_test.
#pragma once

#include <gtest/gtest.h>

#include <cstddef>

namespace curricullm::test_support {

// Every value of `a` equals `b`'s; more than half of them differ from `other`'s.
template <class Values>
void expect_same_bits_and_not(const Values& a, const Values& b, const Values& other) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), other.size());
  size_t differ = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k], b[k]) << k;
    differ += a[k] != other[k];
  }
  EXPECT_GT(differ, a.size() / 2);
}

}  // namespace curricullm::test_support
