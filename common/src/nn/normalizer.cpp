// Running per-variable mean/variance with Chan et al.'s parallel merge, in double precision.
//
// State: mean, M2 = sum of squared deviations from the mean, count. A batch is reduced with a
// two-pass mean/M2 (numerically stable) and merged:
//   delta = mean_b - mean,  n = count + n_b
//   mean += delta * n_b / n
//   M2   += M2_b + delta^2 * count * n_b / n
// Variance is the population variance M2 / count (numpy's var with ddof = 0).
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "skyforge/nn/mlp.h"

namespace skyforge::nn {

RunningNormalizer::RunningNormalizer(std::span<const double> prior_mean, std::span<const double> prior_std,
                                     double prior_count)
    : mean_(prior_mean.begin(), prior_mean.end()), m2_(prior_mean.size(), 0.0), count_(prior_count) {
  if (prior_std.size() != prior_mean.size()) {
    throw std::invalid_argument("RunningNormalizer: prior_mean has " + std::to_string(prior_mean.size()) +
                                " entries but prior_std has " + std::to_string(prior_std.size()));
  }
  if (!(prior_count >= 0.0) || !std::isfinite(prior_count)) {
    throw std::invalid_argument("RunningNormalizer: prior_count must be finite and >= 0");
  }
  for (std::size_t i = 0; i < prior_std.size(); ++i) {
    if (!(prior_std[i] >= 0.0) || !std::isfinite(prior_std[i]) || !std::isfinite(prior_mean[i])) {
      throw std::invalid_argument("RunningNormalizer: prior " + std::to_string(i) +
                                  " must have a finite mean and a finite std >= 0");
    }
    // prior_count pseudo-samples with the prior's mean and (population) variance.
    m2_[i] = prior_std[i] * prior_std[i] * prior_count;
  }
}

RunningNormalizer::RunningNormalizer(std::size_t dim) : mean_(dim, 0.0), m2_(dim, 0.0) {}

void RunningNormalizer::update(std::span<const float> data, std::size_t n) {
  const std::size_t d = dim();
  if (data.size() != d * n) {
    throw std::invalid_argument("RunningNormalizer::update: " + std::to_string(data.size()) +
                                " values for " + std::to_string(n) + " samples of dim " + std::to_string(d));
  }
  if (n == 0 || d == 0) return;
  const Eigen::Map<const Eigen::MatrixXf> x(data.data(), static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(n));
  const double nb = static_cast<double>(n);
  // Two-pass batch statistics in double.
  const Eigen::VectorXd batch_mean = x.cast<double>().rowwise().sum() / nb;
  const Eigen::VectorXd batch_m2 = (x.cast<double>().colwise() - batch_mean).rowwise().squaredNorm();
  const double total = count_ + nb;
  const double w_new = nb / total;
  const double w_cross = count_ * nb / total;
  for (std::size_t i = 0; i < d; ++i) {
    const auto ei = static_cast<Eigen::Index>(i);
    const double delta = batch_mean(ei) - mean_[i];
    mean_[i] += delta * w_new;
    m2_[i] += batch_m2(ei) + delta * delta * w_cross;
  }
  count_ = total;
}

std::vector<double> RunningNormalizer::stddev(double min_std) const {
  std::vector<double> s(dim());
  for (std::size_t i = 0; i < s.size(); ++i) {
    // No samples (and no prior weight): unit scale, so normalize() only centres.
    const double sd = count_ > 0.0 ? std::sqrt(std::max(m2_[i], 0.0) / count_) : 1.0;
    s[i] = std::max(sd, min_std);
  }
  return s;
}

void RunningNormalizer::normalize(std::span<float> data, std::size_t n, double min_std) const {
  const std::size_t d = dim();
  if (data.size() != d * n) {
    throw std::invalid_argument("RunningNormalizer::normalize: " + std::to_string(data.size()) +
                                " values for " + std::to_string(n) + " samples of dim " + std::to_string(d));
  }
  // Per variable (one sqrt each), then over samples; no allocation.
  for (std::size_t i = 0; i < d; ++i) {
    const double sd = count_ > 0.0 ? std::sqrt(std::max(m2_[i], 0.0) / count_) : 1.0;
    const double inv = 1.0 / std::max(sd, min_std);
    const double mu = mean_[i];
    for (std::size_t j = 0; j < n; ++j) {
      float& v = data[j * d + i];
      v = static_cast<float>((static_cast<double>(v) - mu) * inv);
    }
  }
}

void RunningNormalizer::restore(std::span<const double> mean, std::span<const double> m2, double count) {
  if (mean.size() != m2.size()) {
    throw std::invalid_argument("RunningNormalizer::restore: mean has " + std::to_string(mean.size()) +
                                " entries but m2 has " + std::to_string(m2.size()));
  }
  if (!(count >= 0.0) || !std::isfinite(count)) {
    throw std::invalid_argument("RunningNormalizer::restore: count must be finite and >= 0");
  }
  mean_.assign(mean.begin(), mean.end());
  m2_.assign(m2.begin(), m2.end());
  count_ = count;
}

}  // namespace skyforge::nn
