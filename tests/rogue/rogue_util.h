// What the rogue tests share: spawned Skyforge processes that are always reaped, a clean
// SIGTERM stop that must exit 0, the shared-memory files a child mapped (removed if left), logs.
#pragma once

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../dds/child_util.h"

namespace skyforge::dds::rogue {

using namespace std::chrono_literals;

struct Child {
  pid_t pid = 0;
  std::string log;
  testing::ChildReaper reaper{0};
};

inline void spawn(Child& c, const std::vector<std::string>& args, const std::string& log) {
  c.pid = testing::spawn_logged(args, log);
  ASSERT_GT(c.pid, 0) << "cannot spawn " << args[0];
  c.reaper.pid = c.pid;
  c.log = log;
}

// SIGTERM, then wait (up to 15 s) for exit status 0.
inline void stop(Child& c, const char* what) {
  if (c.pid <= 0) return;
  ASSERT_EQ(0, ::kill(c.pid, SIGTERM));
  int status = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (::waitpid(c.pid, &status, WNOHANG) == 0) {
    ASSERT_LT(std::chrono::steady_clock::now() - t0, 15s) << what << " did not stop on SIGTERM";
    std::this_thread::sleep_for(20ms);
  }
  c.reaper.pid = 0;
  c.pid = 0;
  EXPECT_TRUE(WIFEXITED(status)) << what << " ended by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), 0) << what;
}

// The /dev/shm files a process has mapped (Fast DDS segments, port files, semaphores).
inline void add_shm_files(pid_t pid, std::set<std::string>& out) {
  std::ifstream maps("/proc/" + std::to_string(pid) + "/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const auto at = line.find("/dev/shm/");
    if (at == std::string::npos) continue;
    std::string path = line.substr(at);
    if (const auto del = path.find(" (deleted)"); del != std::string::npos) path.resize(del);
    out.insert(path);
  }
}

// Removes the listed files when it goes (declared before the children: runs after their reapers,
// so also after a failed assertion killed them).
struct ShmSweeper {
  std::set<std::string> files;
  ~ShmSweeper() {
    std::error_code ec;
    for (const auto& f : files) std::filesystem::remove(f, ec);
  }
};

// Waits up to `timeout` for the child to exit on its own; its wait status, or -1 if it did not.
inline int wait_exit(Child& c, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (::waitpid(c.pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() >= deadline) return -1;
    std::this_thread::sleep_for(50ms);
  }
  c.reaper.pid = 0;
  c.pid = 0;
  return status;
}

inline std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline int count_lines(const std::string& text, const std::string& needle) {
  int n = 0;
  for (std::size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

}  // namespace skyforge::dds::rogue
