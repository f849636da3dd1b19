// A valid TransitionBatch of n transitions (obs 13, action 3) whose values encode `seq`, for
// the DDS tests and benchmark.
#pragma once

#include "skyforge/idl/skyforge.h"

namespace skyforge::dds::testing {

inline msg::TransitionBatch make_batch(std::uint32_t actor, std::uint64_t seq, std::uint32_t n) {
  msg::TransitionBatch b;
  b.schema_version(msg::TYPES_VERSION);
  b.actor_id(actor);
  b.seq(seq);
  b.count(n);
  b.obs_dim(13);
  b.action_dim(3);
  b.obs().resize(n * 13);
  b.next_obs().resize(n * 13);
  for (std::uint32_t i = 0; i < n * 13; ++i) {
    b.obs()[i] = static_cast<float>(seq % 1000) + 0.001f * static_cast<float>(i);
    b.next_obs()[i] = -b.obs()[i];
  }
  b.action().assign(n * 3, 0.5f);
  b.reward().resize(n);
  for (std::uint32_t i = 0; i < n; ++i) b.reward()[i] = static_cast<float>(i);
  b.done().assign(n, 0);
  return b;
}

}  // namespace skyforge::dds::testing
