# replay: the replay core (ring buffer, uniform and prioritized sampling, rate limiter).
# Thread-safe, no DDS. The replay server process (issue 4) wraps it.
skyforge_library(replay_core SOURCES src/replay.cpp DEPS skyforge::common Threads::Threads)
