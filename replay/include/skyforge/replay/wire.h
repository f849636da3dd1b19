// The replay side of the wire: replay samples to and from SampleBatch messages. The only replay
// code that sees the DDS message types, so the replay core stays free of them.
#pragma once

#include <cstddef>
#include <cstdint>

#include "skyforge/idl/skyforge.h"
#include "skyforge/replay/replay.h"

namespace skyforge::replay {

// Mini-batch k of a validated SampleBatch into `out` (resized).
void extract_minibatch(const msg::SampleBatch& b, std::size_t k, Batch& out);
// A replay sample of num_batches * batch_size transitions into a message (arrays copied).
void fill_sample_batch(const Batch& in, std::uint32_t num_batches, std::uint32_t batch_size, msg::SampleBatch& out);

}  // namespace skyforge::replay
