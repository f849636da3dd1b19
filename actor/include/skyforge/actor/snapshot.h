// Saving and loading trained policies. A policy file is a PolicySnapshot in the sealed envelope
// every Skyforge checkpoint has (skyforge/common/checkpoint.h: kind "policy", schema version,
// CRC-32C of the payload). Writes are atomic: temporary file, fsync, rename. Loading checks the
// envelope, then validates everything, and throws std::runtime_error naming the problem; files
// of the earlier format (a bare PolicySnapshot ending in its own crc32c field) still load,
// while a bare one without a checksum is refused.
#pragma once

#include <string>

#include "skyforge/actor/policy.h"
#include "skyforge/common/checkpoint.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/config/policy.pb.h"
#include "skyforge/flight/flight_command.h"

namespace skyforge::actor {

inline constexpr std::uint32_t kPolicySchemaVersion = 1;
inline constexpr const char* kPolicyCheckpointKind = "policy";

config::PolicySnapshot make_snapshot(const nn::Mlp& actor, std::span<const double> mean, std::span<const double> std);
// Checks sizes, finiteness and schema version; throws std::runtime_error otherwise.
Policy policy_from_snapshot(const config::PolicySnapshot& s);

// Throws ConfigError (naming `what`) when the snapshot cannot fly under `cfg`: a different
// observation (size, accelerations, last action) or action scaling than it was trained with.
// Records what the experiment's env makes of the policy's input and output (the observation
// flags, the action scaling, the speed governor and what it computes with), so that flight
// code and skyforge_export can use the snapshot without the config.
// The base PID's gains of env.residual_base in text format, the label left out ("" without a
// base): what a residual snapshot records and check_snapshot_fits compares.
std::string residual_gains(const config::Experiment& cfg);
void set_env_fields(const config::Experiment& cfg, config::PolicySnapshot& s);
void check_snapshot_fits(const config::PolicySnapshot& s, const config::Experiment& cfg, const std::string& what);
// The flight command the snapshot's policy was trained with (its `flight` field, or for older
// snapshots what their separate fields give: the world frame, no rate limit).
skyforge_fc_params snapshot_flight(const config::PolicySnapshot& s);

void save_snapshot(const std::string& path, const config::PolicySnapshot& s);
config::PolicySnapshot load_snapshot(const std::string& path);

// Atomic file writes live in common (skyforge/common/checkpoint.h).
using skyforge::write_file_atomic;

}  // namespace skyforge::actor
