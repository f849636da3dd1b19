#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <stdexcept>
#include <vector>

#include "skyforge/common/rng.h"
#include "skyforge/nn/mlp.h"

namespace skyforge::nn {
namespace {

constexpr std::size_t kDim = 4;

// (dim, n) column-major samples; variables with very different means and scales, one with a
// large mean relative to its spread (where a naive sum-of-squares variance would lose digits).
std::vector<float> make_data(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  const double mean[kDim] = {0.0, -5.0, 1000.0, 3.0};
  const double sd[kDim] = {1.0, 0.1, 0.5, 20.0};
  std::vector<float> d(kDim * n);
  for (std::size_t j = 0; j < n; ++j)
    for (std::size_t i = 0; i < kDim; ++i) d[j * kDim + i] = static_cast<float>(rng.normal(mean[i], sd[i]));
  return d;
}

// numpy-style two-pass statistics: mean = sum / n, var = sum((x - mean)^2) / n (ddof 0).
void two_pass(const std::vector<float>& d, std::size_t dim, std::vector<double>& mean, std::vector<double>& var) {
  const std::size_t n = d.size() / dim;
  mean.assign(dim, 0.0);
  var.assign(dim, 0.0);
  for (std::size_t j = 0; j < n; ++j)
    for (std::size_t i = 0; i < dim; ++i) mean[i] += d[j * dim + i];
  for (auto& m : mean) m /= static_cast<double>(n);
  for (std::size_t j = 0; j < n; ++j)
    for (std::size_t i = 0; i < dim; ++i) {
      const double e = d[j * dim + i] - mean[i];
      var[i] += e * e;
    }
  for (auto& v : var) v /= static_cast<double>(n);
}

void expect_rel(double a, double b, double tol, const char* what, std::size_t i) {
  EXPECT_LE(std::abs(a - b), tol * std::max(std::abs(b), 1e-12)) << what << "[" << i << "]: " << a << " vs " << b;
}

TEST(RunningNormalizer, ChunkedEqualsSingleUpdateAndTwoPass) {
  const std::size_t n = 1000;
  const std::vector<float> data = make_data(n, 1);
  RunningNormalizer whole(kDim), chunked(kDim);
  whole.update(data, n);
  // Uneven chunks, including a single sample and an empty update.
  const std::size_t sizes[] = {1, 7, 0, 100, 256, 3, 633};
  std::size_t at = 0;
  for (std::size_t s : sizes) {
    chunked.update(std::span<const float>(data).subspan(at * kDim, s * kDim), s);
    at += s;
  }
  ASSERT_EQ(at, n);
  std::vector<double> ref_mean, ref_var;
  two_pass(data, kDim, ref_mean, ref_var);
  EXPECT_EQ(whole.count(), static_cast<double>(n));
  EXPECT_EQ(chunked.count(), static_cast<double>(n));
  const std::vector<double> sd_whole = whole.stddev(0.0), sd_chunked = chunked.stddev(0.0);
  double worst = 0;
  for (std::size_t i = 0; i < kDim; ++i) {
    expect_rel(whole.mean()[i], ref_mean[i], 1e-9, "whole mean", i);
    expect_rel(chunked.mean()[i], ref_mean[i], 1e-9, "chunked mean", i);
    expect_rel(whole.m2()[i] / whole.count(), ref_var[i], 1e-9, "whole var", i);
    expect_rel(chunked.m2()[i] / chunked.count(), ref_var[i], 1e-9, "chunked var", i);
    expect_rel(chunked.m2()[i], whole.m2()[i], 1e-9, "chunked vs whole m2", i);
    expect_rel(sd_chunked[i], std::sqrt(ref_var[i]), 1e-9, "stddev", i);
    expect_rel(sd_whole[i], sd_chunked[i], 1e-9, "stddev whole vs chunked", i);
    worst = std::max(worst, std::abs(chunked.m2()[i] / chunked.count() - ref_var[i]) / ref_var[i]);
  }
  std::cout << "[normalizer] worst relative variance error (chunked vs two-pass): " << worst << "\n";
}

TEST(RunningNormalizer, OneSampleAtATime) {
  const std::size_t n = 300;
  const std::vector<float> data = make_data(n, 2);
  RunningNormalizer r(kDim);
  for (std::size_t j = 0; j < n; ++j) r.update(std::span<const float>(data).subspan(j * kDim, kDim), 1);
  std::vector<double> ref_mean, ref_var;
  two_pass(data, kDim, ref_mean, ref_var);
  for (std::size_t i = 0; i < kDim; ++i) {
    expect_rel(r.mean()[i], ref_mean[i], 1e-9, "mean", i);
    expect_rel(r.m2()[i] / r.count(), ref_var[i], 1e-9, "var", i);
  }
}

TEST(RunningNormalizer, NormalizeGivesZeroMeanUnitStd) {
  const std::size_t n = 2000;
  const std::vector<float> data = make_data(n, 3);
  RunningNormalizer r(kDim);
  r.update(data, n);
  std::vector<float> z = data;
  r.normalize(z, n);
  std::vector<double> mean, var;
  two_pass(z, kDim, mean, var);
  for (std::size_t i = 0; i < kDim; ++i) {
    EXPECT_NEAR(mean[i], 0.0, 1e-5) << i;
    EXPECT_NEAR(std::sqrt(var[i]), 1.0, 1e-5) << i;
  }
  // Element-wise: (x - mean) / std.
  const std::vector<double> sd = r.stddev();
  for (std::size_t j = 0; j < 5; ++j)
    for (std::size_t i = 0; i < kDim; ++i)
      EXPECT_NEAR(z[j * kDim + i], (data[j * kDim + i] - r.mean()[i]) / sd[i], 1e-5);
}

TEST(RunningNormalizer, StddevFloor) {
  // A constant variable has std 0, floored at min_std; it normalises to 0, not NaN.
  RunningNormalizer r(2);
  std::vector<float> d = {1.0f, 7.0f, 2.0f, 7.0f, 3.0f, 7.0f};
  r.update(d, 3);
  const std::vector<double> sd = r.stddev(1e-3);
  EXPECT_NEAR(sd[0], std::sqrt(2.0 / 3.0), 1e-12);
  EXPECT_EQ(sd[1], 1e-3);
  EXPECT_EQ(r.stddev(0.5)[1], 0.5);
  std::vector<float> x = {2.0f, 7.0f};
  r.normalize(x, 1);
  EXPECT_NEAR(x[0], 0.0f, 1e-6f);
  EXPECT_EQ(x[1], 0.0f);
  // No data at all: unit scale (normalize only centres).
  RunningNormalizer empty(3);
  EXPECT_EQ(empty.stddev(), (std::vector<double>{1.0, 1.0, 1.0}));
}

TEST(RunningNormalizer, PriorActsAsPseudoSamples) {
  // A prior (mean mu, std sigma, count k) must behave exactly like k real samples with that
  // mean and population std: k/2 at mu + sigma and k/2 at mu - sigma.
  const std::vector<double> mu = {1.0, -2.0, 1000.0, 0.0}, sigma = {2.0, 0.5, 0.25, 3.0};
  const double k = 10;
  RunningNormalizer prior(mu, sigma, k);
  EXPECT_EQ(prior.count(), k);
  for (std::size_t i = 0; i < kDim; ++i) {
    EXPECT_EQ(prior.mean()[i], mu[i]);
    EXPECT_NEAR(prior.stddev(0.0)[i], sigma[i], 1e-12);
  }
  std::vector<float> pseudo(kDim * 10);
  for (std::size_t j = 0; j < 10; ++j)
    for (std::size_t i = 0; i < kDim; ++i)
      pseudo[j * kDim + i] = static_cast<float>(mu[i] + (j % 2 == 0 ? sigma[i] : -sigma[i]));
  RunningNormalizer real(kDim);
  real.update(pseudo, 10);
  const std::size_t n = 50;
  const std::vector<float> data = make_data(n, 4);
  prior.update(data, n);
  real.update(data, n);
  EXPECT_EQ(prior.count(), k + static_cast<double>(n));
  for (std::size_t i = 0; i < kDim; ++i) {
    expect_rel(prior.mean()[i], real.mean()[i], 1e-9, "mean", i);
    expect_rel(prior.m2()[i], real.m2()[i], 1e-9, "m2", i);
  }
  // The prior pulls the estimate: with 10 pseudo-samples against 50 the mean of variable 0
  // is the weighted average of the two.
  std::vector<double> dm, dv;
  two_pass(data, kDim, dm, dv);
  EXPECT_NEAR(prior.mean()[0], (k * mu[0] + static_cast<double>(n) * dm[0]) / (k + static_cast<double>(n)), 1e-9);
}

TEST(RunningNormalizer, ZeroPriorCountIsPureData) {
  const std::vector<double> mu = {100.0, 100.0, 100.0, 100.0}, sigma = {5.0, 5.0, 5.0, 5.0};
  RunningNormalizer prior(mu, sigma, 0.0);
  RunningNormalizer plain(kDim);
  const std::vector<float> data = make_data(64, 5);
  prior.update(data, 64);
  plain.update(data, 64);
  for (std::size_t i = 0; i < kDim; ++i) {
    expect_rel(prior.mean()[i], plain.mean()[i], 1e-12, "mean", i);
    expect_rel(prior.m2()[i], plain.m2()[i], 1e-12, "m2", i);
  }
}

TEST(RunningNormalizer, RestoreRoundTrips) {
  const std::vector<float> a = make_data(100, 6), b = make_data(37, 7);
  RunningNormalizer r(kDim);
  r.update(a, 100);
  RunningNormalizer copy;
  copy.restore(r.mean(), r.m2(), r.count());
  EXPECT_EQ(copy.dim(), kDim);
  EXPECT_EQ(copy.count(), r.count());
  EXPECT_EQ(copy.stddev(), r.stddev());
  r.update(b, 37);
  copy.update(b, 37);
  for (std::size_t i = 0; i < kDim; ++i) {
    EXPECT_EQ(copy.mean()[i], r.mean()[i]);
    EXPECT_EQ(copy.m2()[i], r.m2()[i]);
  }
  std::vector<float> x = b, y = b;
  r.normalize(x, 37);
  copy.normalize(y, 37);
  EXPECT_EQ(x, y);
}

TEST(RunningNormalizer, RejectsBadArguments) {
  RunningNormalizer r(3);
  std::vector<float> d(7);
  EXPECT_THROW(r.update(d, 2), std::invalid_argument);
  EXPECT_THROW(r.normalize(d, 2), std::invalid_argument);
  const std::vector<double> m2(2), m3(3);
  EXPECT_THROW(RunningNormalizer(m3, m2, 1.0), std::invalid_argument);
  EXPECT_THROW(RunningNormalizer(m3, m3, -1.0), std::invalid_argument);
  EXPECT_THROW(r.restore(m3, m2, 1.0), std::invalid_argument);
  EXPECT_THROW(r.restore(m3, m3, -1.0), std::invalid_argument);
}

}  // namespace
}  // namespace skyforge::nn
