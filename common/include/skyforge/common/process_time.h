// CPU time of this process (all its threads), for reports next to wall time. Process-level
// plumbing: not for the pure cores (sim, learning math), which never read a clock.
#pragma once

#include <ctime>

namespace skyforge {

inline double process_cpu_seconds() {
  timespec ts{};
  if (clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts) != 0) return 0.0;
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace skyforge
