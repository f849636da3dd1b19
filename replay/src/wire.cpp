#include "skyforge/replay/wire.h"

#include <algorithm>

namespace skyforge::replay {

void extract_minibatch(const msg::SampleBatch& b, std::size_t k, Batch& out) {
  const std::size_t n = b.batch_size();
  const int od = static_cast<int>(b.obs_dim()), ad = static_cast<int>(b.action_dim());
  out.resize(n, od, ad);
  const std::size_t o = k * n;
  auto copy = [](const auto& src, std::size_t first, std::size_t count, auto& dst) {
    std::copy_n(src.begin() + static_cast<std::ptrdiff_t>(first), count, dst.begin());
  };
  copy(b.obs(), o * od, n * od, out.obs);
  copy(b.next_obs(), o * od, n * od, out.next_obs);
  copy(b.action(), o * ad, n * ad, out.action);
  copy(b.reward(), o, n, out.reward);
  copy(b.done(), o, n, out.done);
  copy(b.weight(), o, n, out.weight);
  copy(b.index(), o, n, out.index);
  copy(b.generation(), o, n, out.generation);
}

void fill_sample_batch(const Batch& in, std::uint32_t num_batches, std::uint32_t batch_size,
                       msg::SampleBatch& out) {
  out.schema_version(msg::TYPES_VERSION);
  out.num_batches(num_batches);
  out.batch_size(batch_size);
  out.obs_dim(static_cast<std::uint32_t>(in.obs_dim));
  out.action_dim(static_cast<std::uint32_t>(in.action_dim));
  const std::size_t n = static_cast<std::size_t>(num_batches) * batch_size;
  out.obs().assign(in.obs.begin(), in.obs.begin() + static_cast<std::ptrdiff_t>(n * in.obs_dim));
  out.next_obs().assign(in.next_obs.begin(), in.next_obs.begin() + static_cast<std::ptrdiff_t>(n * in.obs_dim));
  out.action().assign(in.action.begin(), in.action.begin() + static_cast<std::ptrdiff_t>(n * in.action_dim));
  out.reward().assign(in.reward.begin(), in.reward.begin() + static_cast<std::ptrdiff_t>(n));
  out.done().assign(in.done.begin(), in.done.begin() + static_cast<std::ptrdiff_t>(n));
  out.weight().assign(in.weight.begin(), in.weight.begin() + static_cast<std::ptrdiff_t>(n));
  out.index().assign(in.index.begin(), in.index.begin() + static_cast<std::ptrdiff_t>(n));
  out.generation().assign(in.generation.begin(), in.generation.begin() + static_cast<std::ptrdiff_t>(n));
}

}  // namespace skyforge::replay
