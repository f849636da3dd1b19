// Fully connected networks: the one forward/backward implementation every process shares.
//
// Every matrix product goes through Eigen's blocked GEMM (or its GEMV path for one column)
// with .noalias(), written straight into preallocated workspace matrices; transposes are
// expressed as views (the GEMM kernels pack them), never copied. Eigen only parallelises
// products under OpenMP, which this project does not enable, so everything here runs on the
// calling thread.
#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>

#include "skyforge/nn/mlp.h"

#if defined(EIGEN_HAS_OPENMP) && !defined(EIGEN_DONT_PARALLELIZE)
#error "skyforge::nn expects Eigen not to spawn threads: build without OpenMP or define EIGEN_DONT_PARALLELIZE"
#endif

namespace skyforge::nn {

namespace {

using RefMatrix = Eigen::Ref<Matrix>;
using ConstRefMatrix = Eigen::Ref<const Matrix>;
using ConstVectorMap = Eigen::Map<const Vector>;
using VectorMap = Eigen::Map<Vector>;

// One layer of the forward pass: dst = act(W src + b). Shared by forward() and forward_one()
// so both produce the same bits for a single column.
void layer_forward(const ConstMatrixMap& w, const ConstVectorMap& b, const ConstRefMatrix& src,
                   RefMatrix dst, bool relu, bool tanh_out) {
  dst.noalias() = w * src;  // GEMM (GEMV for one column), no temporary
  if (relu) {
    dst.array() = (dst.colwise() + b).array().max(0.0f);  // bias and ReLU in one pass
  } else if (tanh_out) {
    dst.array() = (dst.colwise() + b).array().tanh();
  } else {
    dst.colwise() += b;
  }
}

// delta *= (act > 0): the ReLU derivative, expressed through the post-activation values.
// (Eigen 3.4 does not vectorise comparisons/select; this loop auto-vectorises.)
void relu_mask(Matrix& delta, const Matrix& act) {
  float* d = delta.data();
  const float* a = act.data();
  const Eigen::Index n = delta.size();
  for (Eigen::Index i = 0; i < n; ++i) d[i] = a[i] > 0.0f ? d[i] : 0.0f;
}

// Resizes only when the shape changes (Eigen's resize() is a no-op for an unchanged size).
void ensure_shape(Matrix& m, Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() != rows || m.cols() != cols) m.resize(rows, cols);
}

std::string shape_str(Eigen::Index r, Eigen::Index c) {
  return "(" + std::to_string(r) + " x " + std::to_string(c) + ")";
}

}  // namespace

void keep_gemm_scratch_resident() {
  static std::once_flag once;
  std::call_once(once, [] {
#ifdef M_MMAP_THRESHOLD
    // Eigen's GEMM allocates its packing buffers (hundreds of KB for 400-300 layers at batch
    // 256) on the heap for every product. With glibc's defaults those come from fresh mmap()s
    // and are unmapped on free, so every product page-faults its scratch back in: measured
    // ~30 % of a TD3 update in skyforge_train. Serve them from the heap and keep it resident.
    mallopt(M_MMAP_THRESHOLD, 64 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
  });
}

Mlp::Mlp(const MlpSpec& spec) : spec_(spec) {
  keep_gemm_scratch_resident();
  if (spec.inputs <= 0) {
    throw std::invalid_argument("MlpSpec: inputs must be > 0, got " + std::to_string(spec.inputs));
  }
  if (spec.outputs <= 0) {
    throw std::invalid_argument("MlpSpec: outputs must be > 0, got " + std::to_string(spec.outputs));
  }
  for (std::size_t i = 0; i < spec.hidden.size(); ++i) {
    if (spec.hidden[i] <= 0) {
      throw std::invalid_argument("MlpSpec: hidden layer " + std::to_string(i) + " size must be > 0, got " +
                                  std::to_string(spec.hidden[i]));
    }
  }
  if (spec.output != Output::kLinear && spec.output != Output::kTanh) {
    throw std::invalid_argument("MlpSpec: unknown output activation");
  }
  dims_.reserve(spec.hidden.size() + 2);
  dims_.push_back(spec.inputs);
  dims_.insert(dims_.end(), spec.hidden.begin(), spec.hidden.end());
  dims_.push_back(spec.outputs);

  std::size_t offset = 0;
  offsets_.reserve(dims_.size() - 1);
  for (std::size_t l = 0; l + 1 < dims_.size(); ++l) {
    offsets_.push_back(offset);
    const auto in = static_cast<std::size_t>(dims_[l]);
    const auto out = static_cast<std::size_t>(dims_[l + 1]);
    offset += out * in + out;
  }
  params_.assign(offset, 0.0f);
}

std::size_t Mlp::bias_offset(int l) const {
  return weight_offset(l) + static_cast<std::size_t>(layer_out(l)) * static_cast<std::size_t>(layer_in(l));
}

void Mlp::init(Rng& rng, float scale, bool init_bias, float output_scale) {
  if (!(scale > 0.0f)) throw std::invalid_argument("Mlp::init: scale must be > 0");
  if (!(output_scale >= 0.0f)) throw std::invalid_argument("Mlp::init: output_scale must be >= 0");
  const int layers = num_layers();
  for (int l = 0; l < layers; ++l) {
    const float s = (l == layers - 1 && output_scale > 0.0f) ? output_scale : scale;
    const double limit = static_cast<double>(s) / std::sqrt(static_cast<double>(layer_in(l)));
    float* w = params_.data() + weight_offset(l);
    const std::size_t nw = static_cast<std::size_t>(layer_out(l)) * static_cast<std::size_t>(layer_in(l));
    for (std::size_t i = 0; i < nw; ++i) w[i] = static_cast<float>(rng.uniform(-limit, limit));
    float* b = params_.data() + bias_offset(l);
    const auto nb = static_cast<std::size_t>(layer_out(l));
    for (std::size_t i = 0; i < nb; ++i) b[i] = init_bias ? static_cast<float>(rng.uniform(-limit, limit)) : 0.0f;
  }
}

void Mlp::forward(const Eigen::Ref<const Matrix>& x, Workspace& ws) const {
  const int layers = num_layers();
  if (layers <= 0) throw std::logic_error("Mlp::forward on an empty (default-constructed) network");
  if (x.rows() != inputs()) {
    throw std::invalid_argument("Mlp::forward: input has " + std::to_string(x.rows()) + " rows, network expects " +
                                std::to_string(inputs()));
  }
  const Eigen::Index batch = x.cols();
  const auto n_act = static_cast<std::size_t>(layers) + 1;
  if (ws.act.size() != n_act) ws.act.resize(n_act);
  ensure_shape(ws.act[0], inputs(), batch);
  ws.act[0] = x;
  for (int l = 0; l < layers; ++l) {
    const auto ul = static_cast<std::size_t>(l);
    ensure_shape(ws.act[ul + 1], layer_out(l), batch);
    const ConstMatrixMap w(params_.data() + weight_offset(l), layer_out(l), layer_in(l));
    const ConstVectorMap b(params_.data() + bias_offset(l), layer_out(l));
    const bool last = l == layers - 1;
    layer_forward(w, b, ws.act[ul], ws.act[ul + 1], !last, last && spec_.output == Output::kTanh);
  }
}

void Mlp::backward(Workspace& ws, const Eigen::Ref<const Matrix>& dy, std::span<float> grad, Matrix* dx) const {
  const int layers = num_layers();
  if (layers <= 0) throw std::logic_error("Mlp::backward on an empty (default-constructed) network");
  if (ws.act.size() != static_cast<std::size_t>(layers) + 1) {
    throw std::invalid_argument("Mlp::backward: workspace does not hold a forward pass of this network");
  }
  const Eigen::Index batch = ws.act[0].cols();
  if (dy.rows() != outputs() || dy.cols() != batch) {
    throw std::invalid_argument("Mlp::backward: dy is " + shape_str(dy.rows(), dy.cols()) + ", expected " +
                                shape_str(outputs(), batch));
  }
  if (grad.size() != params_.size()) {
    throw std::invalid_argument("Mlp::backward: grad has " + std::to_string(grad.size()) + " entries, expected " +
                                std::to_string(params_.size()));
  }
  const auto n_layers = static_cast<std::size_t>(layers);
  if (ws.delta.size() != n_layers) ws.delta.resize(n_layers);

  // Output layer: delta = dL/dz.
  Matrix& d_out = ws.delta[n_layers - 1];
  ensure_shape(d_out, outputs(), batch);
  if (spec_.output == Output::kTanh) {
    const Matrix& y = ws.act[n_layers];
    d_out.array() = dy.array() * (1.0f - y.array().square());
  } else {
    d_out = dy;
  }

  for (int l = layers - 1; l >= 0; --l) {
    const auto ul = static_cast<std::size_t>(l);
    const Matrix& delta = ws.delta[ul];
    const Matrix& a_prev = ws.act[ul];
    MatrixMap dw(grad.data() + weight_offset(l), layer_out(l), layer_in(l));
    VectorMap db(grad.data() + bias_offset(l), layer_out(l));
    dw.noalias() += delta * a_prev.transpose();  // GEMM with a transposed view, no copy
    db.noalias() += delta.rowwise().sum();
    const ConstMatrixMap w(params_.data() + weight_offset(l), layer_out(l), layer_in(l));
    if (l > 0) {
      Matrix& d_prev = ws.delta[ul - 1];
      ensure_shape(d_prev, layer_in(l), batch);
      d_prev.noalias() = w.transpose() * delta;
      relu_mask(d_prev, a_prev);  // a_prev is the ReLU output of layer l-1
    } else if (dx != nullptr) {
      ensure_shape(*dx, inputs(), batch);
      dx->noalias() = w.transpose() * delta;
    }
  }
}

void Mlp::forward_one(std::span<const float> in, std::span<float> out) const {
  const int layers = num_layers();
  if (layers <= 0) throw std::logic_error("Mlp::forward_one on an empty (default-constructed) network");
  if (in.size() != static_cast<std::size_t>(inputs()) || out.size() != static_cast<std::size_t>(outputs())) {
    throw std::invalid_argument("Mlp::forward_one: got " + std::to_string(in.size()) + " inputs and " +
                                std::to_string(out.size()) + " outputs, network has " + std::to_string(inputs()) +
                                " and " + std::to_string(outputs()));
  }
  // Two ping-pong buffers per thread, grown to the widest hidden layer seen so far.
  thread_local std::vector<float> scratch[2];
  int width = 0;
  for (std::size_t i = 1; i + 1 < dims_.size(); ++i) width = std::max(width, dims_[i]);
  for (auto& s : scratch) {
    if (s.size() < static_cast<std::size_t>(width)) s.resize(static_cast<std::size_t>(width));
  }

  const float* src = in.data();
  for (int l = 0; l < layers; ++l) {
    const bool last = l == layers - 1;
    float* dst = last ? out.data() : scratch[static_cast<std::size_t>(l & 1)].data();
    const ConstMatrixMap w(params_.data() + weight_offset(l), layer_out(l), layer_in(l));
    const ConstVectorMap b(params_.data() + bias_offset(l), layer_out(l));
    const ConstMatrixMap a(src, layer_in(l), 1);
    MatrixMap z(dst, layer_out(l), 1);
    layer_forward(w, b, a, z, !last, last && spec_.output == Output::kTanh);
    src = dst;
  }
}

}  // namespace skyforge::nn
