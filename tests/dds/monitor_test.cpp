// skyforge_monitor as a separate process on an isolated domain: it discovers this test's
// participant, records ActorStats (latest per actor), ReplayStats and LearnerStats in its CSV
// files, rejects a sample of another schema version, and after --duration exits 0 with the
// one-line summary and no shared-memory files left behind; a second monitor on the same CSV
// directory appends to those files instead of wiping them. A run member that is discovered but
// sends no stats makes the monitor rejoin the domain once, and the monitor then reads it.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_util.h"
#include "skyforge/dds/dds.h"
#include "skyforge/idl/skyforgePubSubTypes.h"

extern char** environ;

namespace skyforge::dds {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

// Fast DDS shared-memory files (transport segments and ports, data-sharing segments; names in
// /dev/shm) that a live process has mapped or open:
// `proc` is /proc/self or /proc/<pid>. Other processes on this host (other domains) may create and
// leak files of their own while the test runs, so the clean-shutdown check is about ours only.
std::set<std::string> shm_files_of(const std::string& proc) {
  std::set<std::string> out;
  auto add = [&](std::string path) {
    const auto at = path.find("/dev/shm/");
    if (at == std::string::npos) return;
    path = path.substr(at + 9);
    if (const auto sp = path.find(' '); sp != std::string::npos) path.resize(sp);  // " (deleted)"
    if (path.find("fastrtps") != std::string::npos || path.find("fast_datasharing") != std::string::npos)
      out.insert(path);
  };
  std::ifstream maps(proc + "/maps");
  for (std::string line; std::getline(maps, line);) add(line);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(proc + "/fd", ec)) {
    std::error_code ec2;
    const auto target = fs::read_symlink(e.path(), ec2);
    if (!ec2) add(target.string());
  }
  return out;
}

// Files of the SHM ports of `domain` (port numbers 7400 + 250 * domain + 0..249, RTPS mapping).
std::set<std::string> domain_port_files(int domain) {
  std::set<std::string> out;
  const int lo = 7400 + 250 * domain, hi = lo + 250;
  for (const auto& e : fs::directory_iterator("/dev/shm")) {
    const std::string name = e.path().filename().string();
    const auto at = name.find("fastrtps_port");
    if (at == std::string::npos) continue;
    const int port = std::atoi(name.c_str() + at + 13);
    if (port >= lo && port < hi) out.insert(name);
  }
  return out;
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

// The rows of a CSV file as column name -> value (header checked to start with t_s).
std::vector<std::map<std::string, std::string>> read_csv(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::vector<std::map<std::string, std::string>> rows;
  if (!std::getline(in, line)) return rows;
  const auto header = split(line);
  EXPECT_FALSE(header.empty());
  if (!header.empty()) {
    EXPECT_EQ(header[0], "t_s") << p;
  }
  while (std::getline(in, line)) {
    const auto cells = split(line);
    EXPECT_EQ(cells.size(), header.size()) << p << ": " << line;
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < cells.size() && i < header.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(std::move(row));
  }
  return rows;
}

msg::ActorStats actor_stats(std::uint32_t id, int k) {
  msg::ActorStats s;
  s.schema_version(msg::TYPES_VERSION);
  s.actor_id(id);
  s.steps_per_second(1000.0 + id);
  s.env_steps(static_cast<std::uint64_t>(100 * k));
  s.episodes(static_cast<std::uint64_t>(k));
  s.mean_return(1.5);
  s.success_rate(0.25);
  s.policy_version(static_cast<std::uint64_t>(k));
  s.stage(1);
  s.num_envs(4);
  s.weights_latency_p99_ms(2.5);
  s.flow_wait_fraction(0.1);
  s.uptime_s(0.1 * k);
  return s;
}

TEST(Monitor, RecordsStatsRejectsBadVersionExitsCleanly) {
  const int domain = 20 + static_cast<int>((::getpid() + 131) % 200);
  const std::string domain_arg = std::to_string(domain);
  const fs::path dir = fs::temp_directory_path() / ("skyforge_monitor_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string csv_dir = (dir / "csv").string(), out_path = (dir / "stdout.txt").string();

  // Over shared memory (not the default UDP), so that the clean-stop check below has files to check.
  const char* argv[] = {SKYFORGE_MONITOR_BIN, "--quiet", "--csv-dir", csv_dir.c_str(), "--domain", domain_arg.c_str(),
                        "--qos", SKYFORGE_QOS_FILE, "--profile", "skyforge_local_shm", "--duration", "6",
                        "--log-level", "warn", nullptr};
  posix_spawn_file_actions_t actions;
  ASSERT_EQ(0, posix_spawn_file_actions_init(&actions));
  ASSERT_EQ(0, posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_path.c_str(),
                                                O_WRONLY | O_CREAT | O_TRUNC, 0644));
  pid_t pid = 0;
  const auto t_spawn = std::chrono::steady_clock::now();
  const int spawned = posix_spawn(&pid, SKYFORGE_MONITOR_BIN, &actions, nullptr, const_cast<char**>(argv), environ);
  posix_spawn_file_actions_destroy(&actions);
  ASSERT_EQ(0, spawned);
  testing::ChildReaper reaper{pid};  // never leave the monitor running, whatever happens below

  std::set<std::string> ours;  // shared-memory files of this process and the monitor
  {
    DomainOptions o;
    o.domain_id = domain;
    o.profiles_file = SKYFORGE_QOS_FILE;
    o.participant_profile = "skyforge_local_shm";
    o.name = "skyforge_test";
    Participant p(o);
    Writer<msg::ActorStats, msg::ActorStatsPubSubType> actors(p, kActorStatsTopic, "stats_writer");
    Writer<msg::ReplayStats, msg::ReplayStatsPubSubType> replay(p, kReplayStatsTopic, "stats_writer");
    Writer<msg::LearnerStats, msg::LearnerStatsPubSubType> learner(p, kLearnerStatsTopic, "stats_writer");
    ASSERT_TRUE(actors.wait_for_readers(1, 4s)) << "the monitor did not come up";
    ASSERT_TRUE(replay.wait_for_readers(1, 2s));
    ASSERT_TRUE(learner.wait_for_readers(1, 2s));

    // ~3 s at 10 Hz; the stats QoS is best effort, so the bad sample goes out a few times.
    for (int k = 0; k < 30; ++k) {
      ASSERT_EQ(actors.write(actor_stats(0, k)), WriteResult::kOk);
      ASSERT_EQ(actors.write(actor_stats(1, k)), WriteResult::kOk);
      msg::ReplayStats r;
      r.schema_version(msg::TYPES_VERSION);
      r.size(static_cast<std::uint64_t>(64 * k));
      r.inserted(static_cast<std::uint64_t>(64 * k));
      r.updates_scheduled(static_cast<std::uint64_t>(k + 2));
      r.updates_served(static_cast<std::uint64_t>(k));
      r.accepting(true);
      ASSERT_EQ(replay.write(r), WriteResult::kOk);
      msg::LearnerStats l;
      l.schema_version(msg::TYPES_VERSION);
      l.updates(static_cast<std::uint64_t>(10 * k));
      l.policy_version(static_cast<std::uint64_t>(k));
      l.critic_loss(0.5);
      ASSERT_EQ(learner.write(l), WriteResult::kOk);
      if (k % 10 == 5) {
        auto bad = actor_stats(7, k);
        bad.schema_version(msg::TYPES_VERSION + 41);
        ASSERT_EQ(actors.write(bad), WriteResult::kOk);
      }
      std::this_thread::sleep_for(100ms);
    }
    ours = shm_files_of("/proc/self");
    const auto monitors = shm_files_of("/proc/" + std::to_string(pid));
    EXPECT_FALSE(monitors.empty()) << "the monitor uses no shared memory?";
    ours.insert(monitors.begin(), monitors.end());
  }  // our participant leaves: the monitor sees it removed

  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    ASSERT_LT(std::chrono::steady_clock::now() - t_spawn, 15s) << "the monitor did not stop after --duration";
    std::this_thread::sleep_for(20ms);
  }
  reaper.pid = 0;
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);

  const std::string out = read_all(out_path);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      out, m, std::regex(R"(monitor: participants=(\d+) actors=(\d+) replay=(yes|no) learner=(yes|no) rejected=(\d+))")))
      << "no summary line in: " << out;
  EXPECT_GE(std::stoi(m[1]), 1);
  EXPECT_EQ(m[2], "2");  // the bad-version actor 7 is not counted
  EXPECT_EQ(m[3], "yes");
  EXPECT_EQ(m[4], "yes");
  EXPECT_GE(std::stoi(m[5]), 1);
  EXPECT_LE(std::stoi(m[5]), 3);

  std::set<std::string> actor_ids;
  for (const auto& row : read_csv(fs::path(csv_dir) / "actors.csv")) {
    actor_ids.insert(row.at("actor_id"));
    EXPECT_EQ(row.at("schema_version"), std::to_string(msg::TYPES_VERSION));
  }
  EXPECT_EQ(actor_ids, (std::set<std::string>{"0", "1"}));
  const auto replay_rows = read_csv(fs::path(csv_dir) / "replay.csv");
  EXPECT_FALSE(replay_rows.empty());
  if (!replay_rows.empty()) {
    EXPECT_EQ(replay_rows.back().at("accepting"), "1");
  }
  EXPECT_FALSE(read_csv(fs::path(csv_dir) / "learner.csv").empty());
  bool saw_test = false;
  for (const auto& row : read_csv(fs::path(csv_dir) / "participants.csv"))
    saw_test = saw_test || (row.at("name") == "skyforge_test" && row.at("status") == "discovered");
  EXPECT_TRUE(saw_test) << read_all(fs::path(csv_dir) / "participants.csv");

  // A restarted monitor keeps the history: it appends to the same files (one header), after
  // dropping a last line cut short by a kill.
  const fs::path actors_csv = fs::path(csv_dir) / "actors.csv";
  const std::size_t rows_before = read_csv(actors_csv).size();
  { std::ofstream(actors_csv, std::ios::app) << "1.5,4,0"; }  // a torn row, no newline
  {
    const char* argv2[] = {SKYFORGE_MONITOR_BIN, "--quiet", "--csv-dir", csv_dir.c_str(), "--domain",
                           domain_arg.c_str(), "--qos", SKYFORGE_QOS_FILE, "--profile", "skyforge_local_shm",
                           "--duration", "1", "--log-level", "warn",
                           nullptr};
    pid_t pid2 = 0;
    ASSERT_EQ(0, posix_spawn(&pid2, SKYFORGE_MONITOR_BIN, nullptr, nullptr, const_cast<char**>(argv2), environ));
    testing::ChildReaper reaper2{pid2};
    int status2 = 0;
    ASSERT_EQ(::waitpid(pid2, &status2, 0), pid2);
    reaper2.pid = 0;
    ASSERT_TRUE(WIFEXITED(status2));
    EXPECT_EQ(WEXITSTATUS(status2), 0);
  }
  EXPECT_EQ(read_csv(actors_csv).size(), rows_before) << "the restarted monitor lost or garbled rows";
  const std::string text = read_all(actors_csv);
  EXPECT_EQ(text.find("t_s,", 1), std::string::npos) << "a second header was written";
  EXPECT_EQ(text.back(), '\n');
  bool marked = false;  // the restart marker row: the rows after it are the new monitor's
  for (const auto& row : read_csv(fs::path(csv_dir) / "participants.csv"))
    marked = marked || (row.at("name") == "monitor" && row.at("status") == "restarted");
  EXPECT_TRUE(marked) << read_all(fs::path(csv_dir) / "participants.csv");

  // Clean shutdown leaves no shared-memory files behind.
  for (const auto& f : ours) EXPECT_FALSE(fs::exists("/dev/shm/" + f)) << "left behind: /dev/shm/" << f;
  for (const auto& f : domain_port_files(domain)) ADD_FAILURE() << "left behind: /dev/shm/" << f;
  fs::remove_all(dir);
}

// What a participant whose writers the monitor never matched looks like from the monitor: a
// skyforge_actor_N discovered and silent. The monitor leaves and rejoins the domain (once: after
// the rejoin the actor's stats arrive) and keeps reading, and its other reader's stats too.
TEST(Monitor, RejoinsOnceWhenAMemberSendsNoStats) {
  const int domain = 20 + static_cast<int>((::getpid() + 137) % 200);
  const std::string domain_arg = std::to_string(domain);
  const fs::path dir = fs::temp_directory_path() / ("skyforge_monitor_rejoin_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string csv_dir = (dir / "csv").string(), out_path = (dir / "out.txt").string();
  const char* argv[] = {SKYFORGE_MONITOR_BIN, "--quiet", "--csv-dir", csv_dir.c_str(), "--domain", domain_arg.c_str(),
                        "--qos", SKYFORGE_QOS_FILE, "--duration", "9", "--rejoin-after", "2", nullptr};
  posix_spawn_file_actions_t actions;
  ASSERT_EQ(0, posix_spawn_file_actions_init(&actions));
  ASSERT_EQ(0, posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_path.c_str(),
                                                O_WRONLY | O_CREAT | O_TRUNC, 0644));
  ASSERT_EQ(0, posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO));
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, SKYFORGE_MONITOR_BIN, &actions, nullptr, const_cast<char**>(argv), environ);
  posix_spawn_file_actions_destroy(&actions);
  ASSERT_EQ(0, spawned);
  testing::ChildReaper reaper{pid};
  {
    DomainOptions o;
    o.domain_id = domain;
    o.profiles_file = SKYFORGE_QOS_FILE;
    o.name = "skyforge_actor_5";
    Participant p(o);
    Writer<msg::ActorStats, msg::ActorStatsPubSubType> actors(p, kActorStatsTopic, "stats_writer");
    ASSERT_TRUE(actors.wait_for_readers(1, 4s)) << "the monitor did not come up";
    // Silent for 3.5 s: the monitor gives up on this membership after 2 s and rejoins.
    std::this_thread::sleep_for(3500ms);
    for (int k = 0; k < 30; ++k) {
      ASSERT_EQ(actors.write(actor_stats(5, k)), WriteResult::kOk);
      std::this_thread::sleep_for(100ms);
    }
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  reaper.pid = 0;
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const std::string out = read_all(out_path);
  const std::string warning = "monitor: no stats from skyforge_actor_5 in the 2 s since discovery: leaving and "
                              "rejoining the domain (1 of 3)";
  EXPECT_NE(out.find(warning), std::string::npos) << out;
  EXPECT_EQ(out.find("(2 of 3)"), std::string::npos) << "rejoined again after the actor was heard: " << out;
  EXPECT_NE(out.find("monitor: participants=1 actors=1"), std::string::npos) << out;
  std::set<std::string> versions;
  for (const auto& row : read_csv(fs::path(csv_dir) / "actors.csv")) versions.insert(row.at("policy_version"));
  EXPECT_GE(versions.size(), 10u) << "the rejoined monitor missed the actor's stats";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skyforge::dds
