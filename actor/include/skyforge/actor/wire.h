// The actor side of the wire: policy weights to and from PolicyWeights messages, finished
// episodes into EpisodeBatch messages. The only actor code that sees the DDS message types, so
// the actor core stays free of them and the wire types free of the core.
#pragma once

#include <cstdint>
#include <span>

#include "skyforge/actor/policy.h"
#include "skyforge/idl/skyforge.h"
#include "skyforge/nn/mlp.h"
#include "skyforge/sim/batch_env.h"

namespace skyforge::actor {

// The actor network and its normaliser as a weights message (publish_time_ns: now, steady clock).
msg::PolicyWeights to_weights(const nn::Mlp& actor, std::span<const double> mean, std::span<const double> std,
                              std::uint64_t version, std::uint64_t env_steps);
// Sets `policy` from a validated weights message, rebuilding it when the architecture differs.
void apply_weights(const msg::PolicyWeights& w, Policy& policy);

// Finished episodes into an EpisodeBatch (count, arrays); header fields are the caller's.
void fill_episodes(std::span<const sim::EpisodeSummary> episodes, msg::EpisodeBatch& out);

}  // namespace skyforge::actor
