// Conversions between the DDS message types and the cores (policy, replay batches, episode
// summaries). The processes are thin: they move data through these functions and nothing else
// touches both worlds.
#pragma once

#include <span>
#include <vector>

#include "skyforge/actor/policy.h"
#include "skyforge/idl/skyforge.h"
#include "skyforge/nn/mlp.h"
#include "skyforge/replay/replay.h"
#include "skyforge/sim/batch_env.h"

namespace skyforge::dds {

// Steady-clock nanoseconds (CLOCK_MONOTONIC: comparable between processes on one host).
std::uint64_t steady_now_ns();

msg::PolicyWeights to_weights(const nn::Mlp& actor, std::span<const double> mean, std::span<const double> std,
                              std::uint64_t version, std::uint64_t env_steps);
// Sets `policy` from a validated weights message, rebuilding it when the architecture differs.
void apply_weights(const msg::PolicyWeights& w, actor::Policy& policy);

// Mini-batch k of a validated SampleBatch into `out` (resized).
void extract_minibatch(const msg::SampleBatch& b, std::size_t k, replay::Batch& out);
// A replay sample of num_batches * batch_size transitions into a message (arrays copied).
void fill_sample_batch(const replay::Batch& in, std::uint32_t num_batches, std::uint32_t batch_size,
                       msg::SampleBatch& out);

// Finished episodes into an EpisodeBatch (count, arrays); header fields are the caller's.
void fill_episodes(std::span<const sim::EpisodeSummary> episodes, msg::EpisodeBatch& out);

}  // namespace skyforge::dds
