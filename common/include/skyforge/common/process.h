// What every Skyforge executable shares, DDS or not: stop signals, the one mapping from errors
// to exit codes, and a few facts about the running process.
#pragma once

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <random>

#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"

namespace skyforge {

// Exit codes: 0 done, 1 runtime failure, 2 bad input (config, checkpoint, command line). The
// launcher restarts on 1 and stops the run on 2 (deploy/launch.sh).
inline constexpr int kExitOk = 0, kExitFailure = 1, kExitBadInput = 2;

// The body of a main(): runs body() and turns what it throws into one clear line on stderr
// naming the program and the exit code above. BadInput is any other exception type the caller
// treats as bad input (e.g. its own usage error); by default none.
struct NoOtherBadInput {
  const char* what() const noexcept { return ""; }
};
template <class BadInput = NoOtherBadInput, class Body>
int run_main(const char* program, Body&& body) {
  try {
    return body();
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s: %s\n", program, e.what());
    return kExitBadInput;
  } catch (const CheckpointError& e) {
    std::fprintf(stderr, "%s: cannot resume: %s\n", program, e.what());
    return kExitBadInput;
  } catch (const BadInput& e) {
    std::fprintf(stderr, "%s: %s\n", program, e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", program, e.what());
    return kExitFailure;
  }
}

// SIGINT/SIGTERM set one process-wide flag; loops poll stop_requested().
inline std::atomic<bool>& stop_flag() {
  static std::atomic<bool> stop{false};
  return stop;
}
inline void install_stop_signals() {
  std::signal(SIGINT, [](int) { stop_flag() = true; });
  std::signal(SIGTERM, [](int) { stop_flag() = true; });
}
inline bool stop_requested() { return stop_flag().load(std::memory_order_relaxed); }

// Steady-clock nanoseconds (CLOCK_MONOTONIC: comparable between processes on one host).
inline std::uint64_t steady_now_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count());
}

inline double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Peak resident set size of this process (VmHWM), in MiB; 0 if unknown.
inline double peak_rss_mib() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return 0.0;
  char line[256];
  double kib = 0.0;
  while (std::fgets(line, sizeof line, f))
    if (std::sscanf(line, "VmHWM: %lf kB", &kib) == 1) break;
  std::fclose(f);
  return kib / 1024.0;
}

// A random id for this process start (ReplayFlow.instance, PolicyWeights.instance): peers
// tell a restarted process from the one they knew. Never 0.
inline std::uint64_t process_instance_id() {
  std::random_device rd;
  const std::uint64_t r = (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^
                          static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
                          (static_cast<std::uint64_t>(::getpid()) << 16);
  return r == 0 ? 1 : r;
}

}  // namespace skyforge
