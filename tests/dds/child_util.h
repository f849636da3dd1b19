// For tests that spawn a Skyforge process: never leave it running, whatever happens.
#pragma once

#include <signal.h>
#include <sys/wait.h>

namespace skyforge::dds::testing {

struct ChildReaper {
  pid_t pid;
  ~ChildReaper() {
    if (pid > 0 && ::kill(pid, 0) == 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
};

}  // namespace skyforge::dds::testing
