# replay: the replay core (ring buffer, uniform and prioritized sampling, rate limiter).
# Thread-safe, no DDS. The replay server process (tools/replay_node.h) wraps it.
skyforge_library(replay_core SOURCES src/replay.cpp src/schedule.cpp src/nstep.cpp src/sequences.cpp src/flow_gate.cpp src/snapshot_file.cpp DEPS skyforge::common Threads::Threads)
# The replay side of the wire (samples <-> SampleBatch): the core stays free of the DDS types.
skyforge_library(replay_wire SOURCES src/wire.cpp DEPS skyforge::replay_core skyforge_idl_types)

skyforge_executable(skyforge_replay SOURCES tools/replay_main.cpp tools/replay_node.cpp DEPS skyforge::replay_wire skyforge::sim skyforge::dds CLI11::CLI11)
