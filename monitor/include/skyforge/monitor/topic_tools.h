// skyforge_monitor's topic tools: read any Skyforge topic without writing code.
//   --echo TOPIC [--count N] [--full]   each sample as one JSON line (topic_fields.h)
//   --list                              the topics, their types, and the writers and readers seen
//   --record FILE [--topics T,...|all]  samples with their arrival times, to an MCAP file
//                                       (default: the stats topics, the stage, the evaluations)
//   --replay FILE [--speed X]           those samples published again, with their timing
//   (recording.h: the file format, and what replay does with damaged files)
// TOPIC is a topic name (skyforge/actor_stats) or its last part (actor_stats). The monitor's
// --domain, --qos, --profile, --security and --duration (a time limit) apply.
//
// Observing never slows a run: on the reliable data topics (transitions, episodes, sample
// requests and batches, priorities) echo and record read best effort (QoS profile
// observer_reader), so they may miss samples under load; on the latched topics (weights,
// stage) they get the current sample at once, as the actors do.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "skyforge/monitor/monitor_node.h"

namespace skyforge::monitor {

struct TopicToolOptions {
  std::string echo;
  long count = 0;  // 0: until --duration or a stop signal
  bool full = false;
  bool list = false;
  std::string record;
  std::vector<std::string> topics;  // --record: empty = the stats topics and the stage; {"all"}
  std::string replay;
  double speed = 1.0;  // --replay: 2 = twice as fast, 0 = as fast as the writers take them
  bool any() const { return !echo.empty() || list || !record.empty() || !replay.empty(); }
};
void add_topic_tool_options(CLI::App& app, TopicToolOptions& o);

// Runs the one tool `t` asks for with the monitor's connection options; returns the exit code.
// Bad input (an unknown topic, two tools at once, an unreadable or foreign file) throws
// UsageError.
int run_topic_tool(const TopicToolOptions& t, const Options& o);

// The full topic name of `name` (a topic name or its last part); throws UsageError naming the
// topics when it is none of them.
std::string resolve_topic(const std::string& name);

}  // namespace skyforge::monitor
