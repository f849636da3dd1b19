// The one stats helper: population std, and percentiles by linear interpolation between the
// closest ranks (numpy's default); expected values computed with numpy.percentile / numpy.std.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "skyforge/common/stats.h"

namespace skyforge::stats {
namespace {

const std::vector<double> kSample = {3.0, -1.0, 7.5, 2.0, 10.0, 4.25};

TEST(Stats, MeanAndPopulationStd) {
  EXPECT_NEAR(mean(kSample), 4.291666666666667, 1e-15);
  EXPECT_NEAR(stddev(kSample), 3.600974019468745, 1e-14);  // numpy.std (ddof=0)
  EXPECT_EQ(mean(std::vector<double>{2.5}), 2.5);
  EXPECT_EQ(stddev(std::vector<double>{2.5}), 0.0);
  // {100, -50, 10, 80}: the paper's std of returns (1/N).
  EXPECT_NEAR(stddev(std::vector<double>{100, -50, 10, 80}), std::sqrt(14100.0 / 4), 1e-12);
}

TEST(Stats, PercentileInterpolatesLinearlyLikeNumpy) {
  // numpy.percentile(kSample, 100 q) for each q.
  const std::vector<std::pair<double, double>> expected = {
      {0.0, -1.0}, {0.1, 0.5}, {0.25, 2.25}, {0.5, 3.625}, {0.9, 8.75}, {0.99, 9.875}, {1.0, 10.0}};
  for (const auto& [q, want] : expected) EXPECT_NEAR(percentile(kSample, q), want, 1e-12) << "q = " << q;
  const std::vector<double> odd = {5.0, 1.0, 3.0};
  EXPECT_EQ(percentile(odd, 0.25), 2.0);
  EXPECT_NEAR(percentile(odd, 0.99), 4.96, 1e-12);
  EXPECT_EQ(percentile(std::vector<double>{2.0}, 0.37), 2.0);
}

TEST(Stats, MedianIsTheMiddleOrTheMeanOfTheTwoMiddleValues) {
  EXPECT_EQ(median(std::vector<double>{5.0, 1.0, 3.0}), 3.0);
  EXPECT_EQ(median(std::vector<double>{30, 35, 10, 20}), 25.0);
  EXPECT_EQ(median(std::vector<double>{1.5, 4.0, 0.5, 2.5}), 2.0);
  EXPECT_EQ(median(kSample), 3.625);
}

TEST(Stats, EdgeCases) {
  const std::vector<double> none;
  EXPECT_EQ(mean(none), 0.0);
  EXPECT_EQ(stddev(none), 0.0);
  EXPECT_EQ(percentile(none, 0.5), 0.0);
  EXPECT_EQ(median(none), 0.0);
  // q outside [0, 1] is clamped; a NaN q gives NaN.
  EXPECT_EQ(percentile(kSample, -1.0), -1.0);
  EXPECT_EQ(percentile(kSample, 2.0), 10.0);
  EXPECT_TRUE(std::isnan(percentile(kSample, std::nan(""))));
  // The input is not reordered.
  std::vector<double> v = {3, 1, 2};
  EXPECT_EQ(percentile(v, 0.5), 2.0);
  EXPECT_EQ(v, (std::vector<double>{3, 1, 2}));
  // NaNs sort last (no undefined behaviour in the sort), and propagate into mean and std.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> with_nan = {nan, 2.0, 1.0, nan, 3.0};
  EXPECT_EQ(percentile(with_nan, 0.0), 1.0);
  EXPECT_EQ(percentile(with_nan, 0.5), 3.0);
  EXPECT_TRUE(std::isnan(percentile(with_nan, 1.0)));
  EXPECT_TRUE(std::isnan(mean(with_nan)));
  EXPECT_TRUE(std::isnan(stddev(with_nan)));
}

}  // namespace
}  // namespace skyforge::stats
