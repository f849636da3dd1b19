// A replay snapshot file: the one codec of the replay server's snapshots on disk (the node only
// calls it). The file is a sealed "replay" checkpoint (common/checkpoint.h: magic, CRC, atomic
// rename) whose payload is a config::ReplaySnapshot, written and read without ever holding the
// transitions twice:
//   - write_snapshot_file() writes the small fields, then ReplaySnapshot.replay as the buffer's
//     header followed by its transitions as ReplayState.chunks of `chunk_slots` slots, each
//     copied from the live buffer (under its lock) and written before the next is copied;
//   - read_snapshot_file() reads in two passes: every field but the chunks first (so `check`
//     can refuse a snapshot of another config before the buffer is touched), then each chunk in
//     order into the buffer. A flat snapshot of before 2026-12-18 (its arrays in `replay`)
//     reads too.
// The field numbers are the generated ones (config::ReplaySnapshot::kReplayFieldNumber,
// config::ReplayState::kChunksFieldNumber). Errors: CheckpointError (and whatever `check`
// throws); a failed read leaves the buffer empty.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "skyforge/config/checkpoint.pb.h"
#include "skyforge/replay/replay.h"

namespace skyforge::replay {

// `snap`'s `replay` must be buffer.save_header() of the same moment; its chunks are ignored.
void write_snapshot_file(const std::string& path, const config::ReplaySnapshot& snap, const ReplayBuffer& buffer,
                         std::uint64_t chunk_slots = 8192);

// Restores the transitions into `buffer` and returns the other fields (`replay` holding the
// header only). `check(snapshot)` runs before the buffer is changed.
config::ReplaySnapshot read_snapshot_file(const std::string& path, ReplayBuffer& buffer,
                                          const std::function<void(const config::ReplaySnapshot&)>& check);

}  // namespace skyforge::replay
