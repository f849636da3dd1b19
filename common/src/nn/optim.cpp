// Flat-vector optimisation helpers: Adam, global-norm gradient clipping, Polyak averaging.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "skyforge/nn/mlp.h"

namespace skyforge::nn {

namespace {

using ArrayMap = Eigen::Map<Eigen::ArrayXf>;
using ConstArrayMap = Eigen::Map<const Eigen::ArrayXf>;

Eigen::Index as_index(std::size_t n) { return static_cast<Eigen::Index>(n); }

void check_size(const char* what, std::size_t got, std::size_t want) {
  if (got != want) {
    throw std::invalid_argument(std::string(what) + ": size " + std::to_string(got) + ", expected " +
                                std::to_string(want));
  }
}

}  // namespace

Adam::Adam(std::size_t n, const AdamConfig& cfg) : cfg_(cfg), m_(n, 0.0f), v_(n, 0.0f) {
  if (!(cfg.lr > 0.0f)) throw std::invalid_argument("Adam: lr must be > 0");
  if (!(cfg.beta1 >= 0.0f && cfg.beta1 < 1.0f)) throw std::invalid_argument("Adam: beta1 must be in [0, 1)");
  if (!(cfg.beta2 >= 0.0f && cfg.beta2 < 1.0f)) throw std::invalid_argument("Adam: beta2 must be in [0, 1)");
  if (!(cfg.eps >= 0.0f)) throw std::invalid_argument("Adam: eps must be >= 0");
}

void Adam::step(std::span<float> params, std::span<const float> grad) {
  check_size("Adam::step params", params.size(), m_.size());
  check_size("Adam::step grad", grad.size(), m_.size());
  ++t_;
  // Bias corrections in double (beta2^t is close to 1 for small t).
  const double t = static_cast<double>(t_);
  const double bc1 = 1.0 - std::pow(static_cast<double>(cfg_.beta1), t);
  const double bc2 = 1.0 - std::pow(static_cast<double>(cfg_.beta2), t);
  // p -= lr * (m / bc1) / (sqrt(v / bc2) + eps)  ==  p -= step * m / (sqrt(v) * inv_sqrt_bc2 + eps)
  const auto step_size = static_cast<float>(static_cast<double>(cfg_.lr) / bc1);
  const auto inv_sqrt_bc2 = static_cast<float>(1.0 / std::sqrt(bc2));
  const float b1 = cfg_.beta1, b2 = cfg_.beta2, eps = cfg_.eps;
  const float c1 = 1.0f - b1, c2 = 1.0f - b2;

  // Vectorised Eigen expressions, applied block by block so that the three updates of a block
  // run while it is in L1 (4 arrays x 1024 floats = 16 KiB).
  const Eigen::Index n = as_index(m_.size());
  constexpr Eigen::Index kBlock = 1024;
  for (Eigen::Index i = 0; i < n; i += kBlock) {
    const Eigen::Index len = std::min(kBlock, n - i);
    ArrayMap p(params.data() + i, len), m(m_.data() + i, len), v(v_.data() + i, len);
    const ConstArrayMap g(grad.data() + i, len);
    m = b1 * m + c1 * g;
    v = b2 * v + c2 * g.square();
    p -= step_size * m / (v.sqrt() * inv_sqrt_bc2 + eps);
  }
}

void Adam::restore(std::span<const float> m, std::span<const float> v, std::int64_t t) {
  check_size("Adam::restore m", m.size(), m_.size());
  check_size("Adam::restore v", v.size(), v_.size());
  if (t < 0) throw std::invalid_argument("Adam::restore: negative step count");
  m_.assign(m.begin(), m.end());
  v_.assign(v.begin(), v.end());
  t_ = t;
}

float clip_grad_norm(std::span<float> grad, float max_norm) {
  const Eigen::Index n = as_index(grad.size());
  ArrayMap g(grad.data(), n);
  // Sum of squares in 16 fixed lanes of doubles (element i always lands in lane i % 16, and the
  // lanes are combined in a fixed order): the result does not depend on the buffer's memory
  // alignment, which Eigen's vectorised reductions would (they peel an unaligned head), so the
  // same gradients always give the same bits.
  constexpr std::size_t kLanes = 16;
  double lane[kLanes] = {};
  const float* x = grad.data();
  const std::size_t size = grad.size(), body = size - size % kLanes;
  for (std::size_t i = 0; i < body; i += kLanes)
    for (std::size_t k = 0; k < kLanes; ++k) lane[k] += static_cast<double>(x[i + k]) * static_cast<double>(x[i + k]);
  for (std::size_t i = body; i < size; ++i) lane[i - body] += static_cast<double>(x[i]) * static_cast<double>(x[i]);
  for (std::size_t width = kLanes / 2; width > 0; width /= 2)
    for (std::size_t k = 0; k < width; ++k) lane[k] += lane[k + width];
  const double sum_sq = lane[0];
  const double norm = std::sqrt(sum_sq);
  // A non-finite norm is returned untouched so the caller can detect it (scaling would only
  // turn every entry into NaN or 0).
  if (max_norm > 0.0f && std::isfinite(norm) && norm > static_cast<double>(max_norm)) {
    g *= static_cast<float>(static_cast<double>(max_norm) / norm);
  }
  return static_cast<float>(norm);
}

void soft_update(std::span<float> target, std::span<const float> online, float tau) {
  check_size("soft_update online", online.size(), target.size());
  if (!(tau >= 0.0f && tau <= 1.0f)) throw std::invalid_argument("soft_update: tau must be in [0, 1]");
  const Eigen::Index n = as_index(target.size());
  ArrayMap t(target.data(), n);
  const ConstArrayMap o(online.data(), n);
  if (tau == 1.0f) {
    t = o;  // exact copy (also when target holds non-finite values)
  } else {
    t = tau * o + (1.0f - tau) * t;
  }
}

}  // namespace skyforge::nn
