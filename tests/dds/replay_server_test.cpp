// skyforge_replay as a separate process on an isolated domain: good transition batches are
// stored, every malformed one is rejected and counted on skyforge/replay_stats without losing
// what was stored, and SIGTERM shuts it down cleanly (exit 0, no shared-memory files left).
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <limits>
#include <set>
#include <string>
#include <thread>

#include "child_util.h"
#include "skyforge/dds/dds.h"
#include "skyforge/idl/skyforgePubSubTypes.h"
#include "batch_util.h"

extern char** environ;

namespace skyforge::dds {
namespace {

using namespace std::chrono_literals;

std::set<std::string> shm_files() {
  std::set<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm")) {
    const std::string name = e.path().filename().string();
    if (name.find("fastrtps") != std::string::npos) out.insert(name);
  }
  return out;
}

msg::TransitionBatch batch(std::uint64_t seq, std::uint32_t n) { return testing::make_batch(3, seq, n); }

TEST(ReplayServer, StoresGoodRejectsBadShutsDownCleanly) {
  const auto shm_before = shm_files();
  const int domain = 20 + static_cast<int>((::getpid() + 97) % 200);
  const std::string domain_arg = std::to_string(domain);
  const char* argv[] = {SKYFORGE_REPLAY_BIN, "--domain", domain_arg.c_str(), "--qos", SKYFORGE_QOS_FILE,
                        // The paper arm: the batches below have its 13 observations.
                        "--set", "arm: PAPER",
                        "--set", "distributed { stats_period_s: 0.1 }", "--set", "replay { capacity: 10000 min_size_to_sample: 100 }",
                        "--log-level", "warn", nullptr};
  pid_t pid = 0;
  ASSERT_EQ(0, posix_spawn(&pid, SKYFORGE_REPLAY_BIN, nullptr, nullptr, const_cast<char**>(argv), environ));
  testing::ChildReaper reaper{pid};  // never leave the server running, whatever happens below

  {
    DomainOptions o;
    o.domain_id = domain;
    o.profiles_file = SKYFORGE_QOS_FILE;
    o.name = "replay_server_test";
    Participant p(o);
    Writer<msg::TransitionBatch, msg::TransitionBatchPubSubType> writer(p, kTransitionsTopic, "transitions_writer");
    Reader<msg::ReplayStats, msg::ReplayStatsPubSubType> stats(p, kReplayStatsTopic, "stats_reader");
    ASSERT_TRUE(writer.wait_for_readers(1, 20s)) << "the replay server did not come up";

    // 20 good batches interleaved with 6 malformed ones.
    int bad = 0;
    for (std::uint64_t k = 0; k < 20; ++k) {
      ASSERT_EQ(writer.write(batch(k, 64)), WriteResult::kOk);
      if (k % 4 == 1) {
        auto b = batch(1000 + k, 64);
        switch (bad++ % 6) {
          case 0: b.schema_version(42); break;
          case 1: b.obs()[7] = std::numeric_limits<float>::quiet_NaN(); break;
          case 2: b.obs_dim(12); break;
          case 3: b.reward().pop_back(); break;
          case 4: b.count(0); break;
          default: b.next_obs()[0] = 1e12f; break;
        }
        ASSERT_EQ(writer.write(b), WriteResult::kOk);
      }
    }
    // Two more malformed kinds to reach six.
    for (; bad < 6; ++bad) {
      auto b = batch(2000 + static_cast<std::uint64_t>(bad), 64);
      b.action()[0] = std::numeric_limits<float>::infinity();
      ASSERT_EQ(writer.write(b), WriteResult::kOk);
    }
    ASSERT_TRUE(writer.wait_for_acks(10s));

    msg::ReplayStats s;
    bool done = false;
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (!done && std::chrono::steady_clock::now() < deadline) {
      if (!stats.take(s, 500ms)) continue;
      ASSERT_EQ(s.schema_version(), msg::TYPES_VERSION);
      done = s.inserted() == 20u * 64u && s.rejected() == 6u;
    }
    EXPECT_TRUE(done) << "last stats: inserted " << s.inserted() << ", rejected " << s.rejected();
    EXPECT_EQ(s.size(), 20u * 64u);
  }

  ASSERT_EQ(0, ::kill(pid, SIGTERM));
  int status = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    ASSERT_LT(std::chrono::steady_clock::now() - t0, 10s) << "replay server did not stop on SIGTERM";
    std::this_thread::sleep_for(20ms);
  }
  reaper.pid = 0;
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  // Clean shutdown leaves no shared-memory files behind (ours; others' may come and go).
  for (const auto& f : shm_files()) EXPECT_TRUE(shm_before.count(f)) << "left behind: /dev/shm/" << f;
}

}  // namespace
}  // namespace skyforge::dds
