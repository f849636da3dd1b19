// Fully connected networks on Eigen, float32, batched. The single forward-pass implementation
// shared by the learner, actors, evaluation and export checks.
//
// Layout: activations are column-major matrices of shape (features, batch): one column per
// sample. All parameters of a network live in one contiguous float buffer (so a network is
// sent as one message and soft-updated / optimised as one vector), layer by layer:
//   W_0 (out_0 x in, column-major), b_0 (out_0), W_1 (out_1 x out_0), b_1, ...
// Hidden layers use ReLU; the output layer is tanh (actor) or linear (critic).
//
// Process-wide side effect: the first Mlp constructed sets glibc's mmap and trim thresholds
// (mallopt) so that Eigen's per-product GEMM scratch stays resident instead of being mapped
// and page-faulted in on every product (see keep_gemm_scratch_resident in mlp.cpp).
#pragma once

#include <Eigen/Core>
#include <Eigen/StdVector>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "skyforge/common/rng.h"

namespace skyforge::nn {

using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>;  // column-major
// Flat float buffer aligned for the widest SIMD Eigen uses: parameters, gradients and optimiser
// moments live in these, so vectorised loops see the same alignment in every run (same bits).
using AlignedVector = std::vector<float, Eigen::aligned_allocator<float>>;
using Vector = Eigen::Matrix<float, Eigen::Dynamic, 1>;
using MatrixMap = Eigen::Map<Matrix>;
using ConstMatrixMap = Eigen::Map<const Matrix>;

enum class Output { kLinear, kTanh };

struct MlpSpec {
  int inputs = 0;
  std::vector<int> hidden;  // e.g. {400, 300}
  int outputs = 0;
  Output output = Output::kLinear;
  bool operator==(const MlpSpec&) const = default;
};

// Activations kept by forward() for backward(); reusable across calls (no allocation once the
// batch size stops changing).
struct Workspace {
  std::vector<Matrix> act;  // act[0] = input copy, act[i] = output of layer i (post-activation)
  std::vector<Matrix> delta;  // scratch for backward
  const Matrix& output() const { return act.back(); }
};

// Called by every Mlp constructor; idempotent.
void keep_gemm_scratch_resident();

class Mlp {
 public:
  Mlp() = default;
  explicit Mlp(const MlpSpec& spec);

  const MlpSpec& spec() const { return spec_; }
  int num_layers() const { return static_cast<int>(dims_.size()) - 1; }
  int inputs() const { return spec_.inputs; }
  int outputs() const { return spec_.outputs; }
  std::size_t num_params() const { return params_.size(); }
  std::span<float> params() { return params_; }
  std::span<const float> params() const { return params_; }
  // Offsets of layer l's weight matrix and bias inside params() (and any gradient buffer).
  std::size_t weight_offset(int l) const { return offsets_[static_cast<std::size_t>(l)]; }
  std::size_t bias_offset(int l) const;
  // Fan-in and fan-out of layer l.
  int layer_in(int l) const { return dims_[static_cast<std::size_t>(l)]; }
  int layer_out(int l) const { return dims_[static_cast<std::size_t>(l) + 1]; }

  // The paper's initialisation: every weight uniform in [-scale/sqrt(fan_in), scale/sqrt(fan_in)]
  // (scale 2). Biases: the same range when init_bias, else 0. The output layer can be given its
  // own scale (> 0) to start a tanh policy away from saturation; 0 means the same as the rest.
  void init(Rng& rng, float scale = 2.0f, bool init_bias = true, float output_scale = 0.0f);

  // Batched forward: x is (inputs, batch). Result in ws.output() (outputs, batch).
  void forward(const Eigen::Ref<const Matrix>& x, Workspace& ws) const;
  // Backward through the activations of the last forward() on ws. dy: dLoss/dOutput
  // (outputs, batch). Adds dLoss/dParams into grad (num_params(); not zeroed here). If dx is
  // non-null it receives dLoss/dInput (inputs, batch).
  void backward(Workspace& ws, const Eigen::Ref<const Matrix>& dy, std::span<float> grad, Matrix* dx) const;

  // Single-sample inference without allocation after the first call per thread-local scratch;
  // out has outputs() entries.
  void forward_one(std::span<const float> in, std::span<float> out) const;

 private:
  MlpSpec spec_;
  std::vector<int> dims_;             // inputs, hidden..., outputs
  std::vector<std::size_t> offsets_;  // weight offsets per layer
  AlignedVector params_;
};

// Adam (Kingma & Ba) over a flat parameter vector, with bias correction.
struct AdamConfig {
  float lr = 1e-3f;  // paper
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
};

class Adam {
 public:
  Adam() = default;
  Adam(std::size_t n, const AdamConfig& cfg);
  void step(std::span<float> params, std::span<const float> grad);
  std::int64_t steps() const { return t_; }
  std::span<const float> m() const { return m_; }
  std::span<const float> v() const { return v_; }
  // For checkpoints: restores moments and step count (sizes must match).
  void restore(std::span<const float> m, std::span<const float> v, std::int64_t t);
  const AdamConfig& config() const { return cfg_; }

 private:
  AdamConfig cfg_;
  AlignedVector m_, v_;
  std::int64_t t_ = 0;
};

// Scales grad so that its L2 norm is at most max_norm (the paper's gradient threshold 1).
// Returns the norm before clipping. max_norm <= 0 disables clipping.
float clip_grad_norm(std::span<float> grad, float max_norm);

// target <- tau * online + (1 - tau) * target.
void soft_update(std::span<float> target, std::span<const float> online, float tau);

// Running per-variable mean and variance (Chan et al. parallel update, double precision), used
// as the z-score observation normaliser that the learner maintains and ships with the weights.
class RunningNormalizer {
 public:
  RunningNormalizer() = default;
  // Starts from prior mean/std as if `prior_count` samples had been seen (prior_count 0: pure data).
  RunningNormalizer(std::span<const double> prior_mean, std::span<const double> prior_std, double prior_count);
  explicit RunningNormalizer(std::size_t dim);

  std::size_t dim() const { return mean_.size(); }
  double count() const { return count_; }
  // True once `freeze_after` samples have been seen (0 = never): callers stop updating then.
  bool frozen(std::uint64_t freeze_after) const {
    return freeze_after > 0 && count_ >= static_cast<double>(freeze_after);
  }
  // Adds a batch of samples: data is (dim, n) column-major floats.
  void update(std::span<const float> data, std::size_t n);
  std::span<const double> mean() const { return mean_; }
  std::vector<double> stddev(double min_std = 1e-3) const;
  // (x - mean) / std in place for n samples laid out (dim, n).
  void normalize(std::span<float> data, std::size_t n, double min_std = 1e-3) const;
  // For checkpoints and weight messages.
  std::span<const double> m2() const { return m2_; }
  void restore(std::span<const double> mean, std::span<const double> m2, double count);

 private:
  std::vector<double> mean_, m2_;
  double count_ = 0.0;
};

}  // namespace skyforge::nn
