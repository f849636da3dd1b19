// SumTree: set / get / total, find() against a brute-force prefix-sum scan, zero-priority
// leaves never returned (including at the ends of the range and under rounding), capacities
// that are and are not powers of two, updates.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <vector>

#include "skyforge/replay/replay.h"

namespace skyforge::replay {
namespace {

// Smallest i whose inclusive prefix sum exceeds u (the reference for find()).
std::size_t brute_find(const std::vector<double>& p, double u) {
  double prefix = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    prefix += p[i];
    if (prefix > u) return i;
  }
  return p.size();
}

TEST(SumTree, SetGetTotal) {
  SumTree t(5);
  EXPECT_EQ(t.capacity(), 5u);
  EXPECT_EQ(t.total(), 0.0);
  const std::vector<double> p{1.5, 0.0, 2.0, 4.25, 0.25};
  for (std::size_t i = 0; i < p.size(); ++i) t.set(i, p[i]);
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_EQ(t.get(i), p[i]);
  EXPECT_EQ(t.total(), 8.0);
}

TEST(SumTree, UpdatingALeafChangesTotals) {
  SumTree t(6);
  for (std::size_t i = 0; i < 6; ++i) t.set(i, 1.0);
  EXPECT_EQ(t.total(), 6.0);
  t.set(3, 5.0);
  EXPECT_EQ(t.total(), 10.0);
  EXPECT_EQ(t.get(3), 5.0);
  // Prefix sums 1 2 3 8 9 10: u in [3, 8) lands on leaf 3.
  EXPECT_EQ(t.find(2.99), 2u);
  EXPECT_EQ(t.find(3.0), 3u);
  EXPECT_EQ(t.find(7.99), 3u);
  EXPECT_EQ(t.find(8.0), 4u);
  t.set(3, 2.0);
  EXPECT_EQ(t.total(), 7.0);
  EXPECT_EQ(t.find(4.99), 3u);
  EXPECT_EQ(t.find(5.0), 4u);
  t.set(3, 0.0);
  EXPECT_EQ(t.total(), 5.0);
  EXPECT_EQ(t.find(3.0), 4u);
  // Many updates of the same leaves leave no residue: the tree is recomputed, not patched.
  for (int k = 0; k < 10000; ++k) t.set(static_cast<std::size_t>(k % 6), 0.1 * (k % 7));
  for (std::size_t i = 0; i < 6; ++i) t.set(i, 0.0);
  EXPECT_EQ(t.total(), 0.0);
  t.set(5, 0.5);
  EXPECT_EQ(t.total(), 0.5);
  EXPECT_EQ(t.find(0.0), 5u);
}

TEST(SumTree, FindMatchesBruteForceExactly) {
  // Integer priorities: every partial sum is exact in double, so find must agree with the
  // linear scan everywhere, boundaries included.
  Rng rng(42);
  for (std::size_t cap : {1u, 2u, 3u, 7u, 8u, 100u, 1000u, 1024u, 1025u}) {
    SumTree t(cap);
    std::vector<double> p(cap);
    for (std::size_t i = 0; i < cap; ++i) {
      p[i] = rng.uniform01() < 0.3 ? 0.0 : static_cast<double>(1 + rng.uniform_index(10));
      t.set(i, p[i]);
    }
    if (cap == 1) {
      p[0] = 1.0;
      t.set(0, 1.0);
    }
    double total = 0.0;
    for (double x : p) total += x;
    ASSERT_EQ(t.total(), total) << "cap " << cap;
    for (int k = 0; k < 20000; ++k) {
      const double u = rng.uniform01() * total;
      const std::size_t i = t.find(u);
      ASSERT_EQ(i, brute_find(p, u)) << "cap " << cap << " u " << u;
      ASSERT_GT(p[i], 0.0);
    }
    for (double u = 0.0; u < total; u += 1.0) {  // exactly on every prefix boundary
      ASSERT_EQ(t.find(u), brute_find(p, u)) << "cap " << cap << " u " << u;
    }
  }
}

TEST(SumTree, FindMatchesBruteForceWithRealPriorities) {
  Rng rng(7);
  constexpr std::size_t cap = 3000;  // not a power of two
  SumTree t(cap);
  std::vector<double> p(cap);
  for (std::size_t i = 0; i < cap; ++i) {
    p[i] = rng.uniform01() < 0.25 ? 0.0 : std::pow(rng.uniform01(), 3.0) * 10.0;
    t.set(i, p[i]);
  }
  std::vector<double> prefix(cap);
  double s = 0.0;
  for (std::size_t i = 0; i < cap; ++i) prefix[i] = (s += p[i]);
  EXPECT_NEAR(t.total(), s, 1e-9 * s);
  int mismatches = 0;
  for (int k = 0; k < 100000; ++k) {
    const double u = rng.uniform01() * t.total();
    const std::size_t i = t.find(u);
    ASSERT_LT(i, cap);
    ASSERT_GT(p[i], 0.0);
    const std::size_t j = brute_find(p, u);
    if (i != j) {
      // Only allowed when u is within rounding of a boundary (sums taken in another order).
      ++mismatches;
      ASSERT_NEAR(u, prefix[std::min(i, j)], 1e-9 * s);
    }
  }
  EXPECT_LT(mismatches, 5);
}

TEST(SumTree, ZeroPriorityLeavesAreNeverReturned) {
  // Positive leaves only in the middle; zeros at both ends and interleaved.
  constexpr std::size_t cap = 37;
  SumTree t(cap);
  std::vector<double> p(cap, 0.0);
  for (std::size_t i = 10; i < 25; i += 2) p[i] = 0.1 * static_cast<double>(i);  // inexact values
  for (std::size_t i = 0; i < cap; ++i) t.set(i, p[i]);
  const double total = t.total();
  Rng rng(3);
  for (int k = 0; k < 50000; ++k) EXPECT_GT(p[t.find(rng.uniform01() * total)], 0.0);
  // Ends of the range and out-of-range u are clamped onto positive leaves.
  EXPECT_EQ(t.find(0.0), 10u);
  EXPECT_EQ(t.find(-1.0), 10u);
  EXPECT_EQ(t.find(std::numeric_limits<double>::quiet_NaN()), 10u);
  EXPECT_EQ(t.find(std::nextafter(total, 0.0)), 24u);
  EXPECT_EQ(t.find(total), 24u);
  EXPECT_EQ(t.find(total * 2.0), 24u);
  EXPECT_EQ(t.find(std::numeric_limits<double>::infinity()), 24u);
  for (double f = 1.0 - 1e-9; f < 1.0; f = std::nextafter(f, 2.0) + 1e-12) EXPECT_GT(p[t.find(f * total)], 0.0);
}

TEST(SumTree, RoundingNearTheTopNeverReachesAnEmptyRightSubtree) {
  // Many leaves with awkward values, the last half of the tree empty; sweep u just below the
  // total, where (total - left part) can exceed what is really on the right.
  Rng rng(99);
  for (int trial = 0; trial < 50; ++trial) {
    const std::size_t cap = 64 + rng.uniform_index(200);
    SumTree t(cap);
    std::vector<double> p(cap, 0.0);
    const std::size_t used = 1 + rng.uniform_index(cap);
    for (std::size_t i = 0; i < used; ++i) {
      p[i] = rng.uniform01() < 0.5 ? 0.0 : std::exp(rng.normal(0.0, 6.0));
      t.set(i, p[i]);
    }
    if (t.total() <= 0.0) continue;
    double u = t.total();
    for (int k = 0; k < 200; ++k) {
      u = std::nextafter(u, 0.0);
      const std::size_t i = t.find(u);
      ASSERT_LT(i, cap);
      ASSERT_GT(p[i], 0.0) << "trial " << trial << " k " << k;
    }
  }
}

TEST(SumTree, EmptyTreeAndInvalidArguments) {
  SumTree t(4);
  EXPECT_EQ(t.find(0.5), 0u);  // no positive leaf: 0 by convention
  EXPECT_THROW(SumTree(0), std::invalid_argument);
  EXPECT_THROW(t.set(4, 1.0), std::out_of_range);
  EXPECT_THROW(t.get(4), std::out_of_range);
  EXPECT_THROW(t.set(0, -1.0), std::invalid_argument);
  EXPECT_THROW(t.set(0, std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
  EXPECT_THROW(t.set(0, std::numeric_limits<double>::infinity()), std::invalid_argument);
  EXPECT_EQ(t.total(), 0.0);
}

TEST(SumTree, LargeTreeTotal) {
  constexpr std::size_t cap = 1'000'000;
  SumTree t(cap);
  for (std::size_t i = 0; i < cap; ++i) t.set(i, 1.0);
  EXPECT_EQ(t.total(), 1e6);
  EXPECT_EQ(t.find(123456.5), 123456u);
  EXPECT_EQ(t.find(999999.5), 999999u);
}

}  // namespace
}  // namespace skyforge::replay
