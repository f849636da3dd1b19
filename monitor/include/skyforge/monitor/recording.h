// skyforge_monitor --record and --replay (topic_tools.h lists the tools).
//
// --record FILE writes MCAP (never over an existing file: FILE exists, it writes the first
// free FILE-stem.<n>.mcap and says so) (monitor/include/skyforge/monitor/mcap.h), the format of ROS 2 bags,
// which Foxglove, PlotJuggler and the `mcap` CLI open:
//   - one schema per message type: name `skyforge::msg::<Type>`, encoding `omgidl`, data the
//     whole of idl/skyforge.idl (self-contained: it defines every type);
//   - one channel per topic (its DDS name, e.g. `skyforge/actor_stats`), message encoding `cdr`
//     (each message the sample's CDR encoding as on the wire, encapsulation header included),
//     created at the topic's first sample, with metadata: `dds_type`, the writer QoS (profile,
//     reliability, durability, history) and `writer`, the participant name of its first writer;
//   - a Metadata record `skyforge` at the start (types_version, domain, participant profile)
//     and one named `skyforge_recording` at the end (per topic: samples, writers seen,
//     undecodable samples);
//   - log_time: Unix time in ns when the monitor took the sample (monotonic within a file);
//     publish_time the same (DDS's source timestamp is not kept); sequence: per channel, from 0;
//   - chunks of at most 1 MiB, ended at least every second, so a killed recorder leaves all but
//     its last second readable (by --replay and stream readers; not by indexed ones, which
//     need the summary that a clean stop writes: SIGINT, SIGTERM, --duration or --count).
//
// --replay FILE publishes a recording again with its timing (--speed). It reads MCAP files
// and, unchanged, the SKYREC01 files of earlier versions (below); either kind: a record or
// chunk with a bad CRC is skipped and counted, a file cut short is replayed up to the cut, a
// file of another TYPES_VERSION is refused. In MCAP, channels on topics or types this build
// does not know, or not encoded as cdr, are skipped with a warning.
//
// SKYREC01 (read only): the 8-byte magic "SKYREC01", TYPES_VERSION (u32 LE), 4 reserved bytes;
// then per sample: u32 body length, u32 CRC-32C of the body, body = u64 ns since the start,
// u16 topic name length, the name, the CDR encoding.
#pragma once

#include "skyforge/monitor/topic_tools.h"

namespace skyforge::monitor {

int record_topics(const TopicToolOptions& t, const Options& o);
int replay_recording(const TopicToolOptions& t, const Options& o);

}  // namespace skyforge::monitor
