# replay: the replay core (ring buffer, uniform and prioritized sampling, rate limiter).
# Thread-safe, no DDS. The replay server process (issue 4) wraps it.
skyforge_library(replay_core SOURCES src/replay.cpp src/schedule.cpp src/nstep.cpp src/sequences.cpp src/flow_gate.cpp DEPS skyforge::common Threads::Threads)

skyforge_executable(skyforge_replay SOURCES tools/replay_main.cpp tools/replay_node.cpp DEPS skyforge::replay_core skyforge::dds_bridge CLI11::CLI11)
