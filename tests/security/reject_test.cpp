// security_reject: secure mode keeps out what it must. A secure skyforge_replay and a secure
// skyforge_actor run as separate processes on an isolated domain, with files made by
// deploy/security.sh; this test then joins as:
//   - a participant without security, and one whose identity comes from another CA (a second
//     deploy/security.sh directory: self-consistent, but not this deployment's): each tries to
//     read the learner's weights and to inject transitions. Checked: their endpoints never
//     match, their weights reader gets nothing, and the replay's own stats (read by a legitimate
//     monitor identity) show nothing stored and nothing rejected from them; then a legitimate
//     actor identity stores exactly its transitions (so the zero above is not a dead replay);
//   - a legitimate actor identity that tries to publish weights or the curriculum stage, and a
//     monitor identity that tries to publish anything: Fast DDS refuses to create the writer;
//     the actor process's stats and log show it only ever applied the learner's weights.
// Plus the clear errors of a missing file and of files that do not belong together, and which
// files a process picks: its own actor_<id>/ when there is one, else actor/, and the
// revocation list once deploy/security.sh has revoked an identity.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../dds/batch_util.h"
#include "../dds/child_util.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/topics.h"

extern char** environ;

namespace skyforge::dds {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using clock_type = std::chrono::steady_clock;

// Shared-memory files. Other work on the machine (other test runs, other domains) creates and
// removes its own at any time, so "left behind" only counts files of this test's processes:
// those they had mapped (their /proc/PID/maps, noted while they ran) and the port files of
// this test's domain (Fast DDS names them after the RTPS port: 7400 + 250 x domain + 0..249).
bool is_dds_shm(const std::string& name) {
  return name.find("fastrtps") != std::string::npos || name.find("fast_datasharing") != std::string::npos;
}
std::set<std::string> shm_files() {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator("/dev/shm")) {
    const std::string name = e.path().filename().string();
    if (is_dds_shm(name)) out.insert(name);
  }
  return out;
}
std::set<std::string> g_ours;  // DDS shm files mapped by this test or its children
void note_mapped(const std::string& pid) {
  std::ifstream maps("/proc/" + pid + "/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const auto at = line.find("/dev/shm/");
    if (at == std::string::npos) continue;
    std::string name = line.substr(at + 9);
    if (const auto sp = name.find(' '); sp != std::string::npos) name.resize(sp);  // " (deleted)"
    if (is_dds_shm(name)) g_ours.insert(name);
  }
}
bool ours(const std::string& name, int domain) {
  if (g_ours.count(name)) return true;
  const auto at = name.find("fastrtps_port");
  if (at == std::string::npos) return false;
  const int port = std::atoi(name.c_str() + at + 13);
  return port >= 7400 + 250 * domain && port < 7400 + 250 * (domain + 1);
}

std::string read_file(const fs::path& p) {
  std::ifstream f(p);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

// Spawns argv with stdout and stderr into `log`.
pid_t spawn(const std::vector<std::string>& args, const fs::path& log) { return testing::spawn_logged(args, log.string()); }

// SIGTERM, then the exit status within 15 s (-1 if it had to be killed).
int stop(testing::ChildReaper& child) {
  ::kill(child.pid, SIGTERM);
  int status = 0;
  const auto t0 = clock_type::now();
  while (::waitpid(child.pid, &status, WNOHANG) == 0) {
    if (clock_type::now() - t0 > 15s) return -1;  // the reaper SIGKILLs it
    std::this_thread::sleep_for(20ms);
  }
  child.pid = 0;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

msg::PolicyWeights weights(std::uint64_t version) {
  msg::PolicyWeights w;
  w.schema_version(msg::TYPES_VERSION);
  w.version(version);
  w.layer_sizes({13, 3});
  w.output_activation(1);
  w.params().assign(3 * 14, 0.01f);
  w.norm_mean().assign(13, 0.0);
  w.norm_std().assign(13, 1.0);
  return w;
}

// Counts the participants that failed authentication with ours (Fast DDS security callback).
class AuthListener : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  void onParticipantAuthentication(eprosima::fastdds::dds::DomainParticipant*,
                                   eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status == eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT) ++unauthorized;
    else ++authorized;
  }
  std::atomic<int> unauthorized{0}, authorized{0};
};

class SecurityReject : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/skyforge_security_reject_XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    tmp_ = tmpl;
    domain_ = 20 + static_cast<int>((::getpid() + 131) % 200);
    for (const char* d : {"good", "rogue"}) {
      const std::string cmd = std::string(SKYFORGE_SECURITY_SH) + " " + (tmp_ / d).string() + " --days 2 > " +
                              (tmp_ / (std::string(d) + "_security.log")).string() + " 2>&1";
      ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << ":\n" << read_file(tmp_ / (std::string(d) + "_security.log"));
    }
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }

  // Over shared memory (not the default UDP): the check that a clean stop leaves no /dev/shm
  // file of this test's processes needs processes that make some.
  static constexpr const char* kProfile = "skyforge_local_shm";
  DomainOptions options(const std::string& name, const std::string& dir, const std::string& role) const {
    DomainOptions o;
    o.domain_id = domain_;
    o.profiles_file = SKYFORGE_QOS_FILE;
    o.participant_profile = kProfile;
    o.name = name;
    if (!dir.empty()) {
      o.security_dir = (tmp_ / dir).string();
      o.role = role;
    }
    return o;
  }
  std::vector<std::string> process_args(const char* bin) const {
    // The paper arm: the weights and batches this test publishes have its 13 observations.
    return {bin, "--domain", std::to_string(domain_), "--qos", SKYFORGE_QOS_FILE, "--profile", kProfile,
            "--security", (tmp_ / "good").string(),
            "--set", "arm: PAPER", "--set", "distributed { stats_period_s: 0.2 }"};
  }

  fs::path tmp_;
  int domain_ = 0;
};

// What an intruder participant saw in `window`: matches of its endpoints and weights received.
struct IntruderResult {
  int weights_matched = 0, transitions_matched = 0, weights_received = 0, written = 0;
};

IntruderResult intrude(Participant& p, std::chrono::milliseconds window) {
  IntruderResult r;
  TopicReader<msg::PolicyWeights> w(p);
  TopicWriter<msg::TransitionBatch> tx(p);
  const auto end = clock_type::now() + window;
  msg::PolicyWeights got;
  std::uint64_t seq = 0;
  note_mapped("self");
  while (clock_type::now() < end) {
    r.weights_matched = std::max(r.weights_matched, w.matched());
    r.transitions_matched = std::max(r.transitions_matched, tx.matched());
    if (tx.write(testing::make_batch(99, seq++, 64)) == WriteResult::kOk) ++r.written;
    while (w.take(got, 50ms)) ++r.weights_received;
  }
  return r;
}

TEST_F(SecurityReject, IntrudersGetNothingAndActorsCannotPublishWeights) {
  const auto shm_before = shm_files();
  testing::ChildReaper replay{spawn(process_args(SKYFORGE_REPLAY_BIN), tmp_ / "replay.log")};
  ASSERT_GT(replay.pid, 0);
  auto actor_args = process_args(SKYFORGE_ACTOR_BIN);
  actor_args.insert(actor_args.end(), {"--actor-id", "0"});
  testing::ChildReaper actor{spawn(actor_args, tmp_ / "actor.log")};
  ASSERT_GT(actor.pid, 0);

  {
    AuthListener auth;
    auto observer_opt = options("skyforge_monitor", "good", "monitor");
    observer_opt.listener = &auth;
    Participant observer(observer_opt);
    TopicReader<msg::ReplayStats> replay_stats(observer);
    TopicReader<msg::ActorStats> actor_stats(observer);
    Participant learner(options("skyforge_learner", "good", "learner"));
    TopicWriter<msg::PolicyWeights> weights_writer(learner);

    msg::ReplayStats rs;
    msg::ActorStats as;
    // The next stats sample of actor 0 (or of the replay) satisfying `ok`, within `timeout`.
    auto actor_until = [&](auto ok, std::chrono::seconds timeout) {
      const auto end = clock_type::now() + timeout;
      while (clock_type::now() < end)
        if (actor_stats.take(as, 200ms) && as.actor_id() == 0 && ok(as)) return true;
      return false;
    };
    auto replay_until = [&](auto ok, std::chrono::seconds timeout) {
      const auto end = clock_type::now() + timeout;
      while (clock_type::now() < end)
        if (replay_stats.take(rs, 200ms) && ok(rs)) return true;
      return false;
    };

    // The legitimate path works: the learner identity's weights reach the actor process.
    const auto t0 = clock_type::now();
    ASSERT_TRUE(weights_writer.wait_for_readers(1, 30s)) << "the secure actor never matched the learner's weights";
    ASSERT_EQ(weights_writer.write(weights(7)), WriteResult::kOk);
    ASSERT_TRUE(actor_until([](const msg::ActorStats& s) { return s.policy_version() == 7; }, 30s))
        << "the secure actor did not apply the learner's weights";
    std::printf("secure actor applied the learner's weights %.2f s after the participants were created\n",
                std::chrono::duration<double>(clock_type::now() - t0).count());
    ASSERT_TRUE(replay_until([](const msg::ReplayStats&) { return true; }, 20s)) << "no replay stats";
    EXPECT_EQ(rs.inserted(), 0u);

    // (a) Intruders: no security at all, and a consistent identity from another CA.
    for (const char* who : {"none", "rogue"}) {
      SCOPED_TRACE(std::string("intruder with security ") + who);
      const int unauthorized_before = auth.unauthorized;
      IntruderResult r;
      {
        Participant intruder(std::string(who) == "none" ? options("skyforge_actor_99", "", "")
                                                        : options("skyforge_actor_99", "rogue", "actor"));
        r = intrude(intruder, 6s);
      }
      std::printf("intruder (%s): wrote %d batches; matched weights %d, transitions %d; weights received %d; "
                  "authentication failures reported to a member during it: %d\n",
                  who, r.written, r.weights_matched, r.transitions_matched, r.weights_received,
                  auth.unauthorized - unauthorized_before);
      EXPECT_GT(r.written, 10);
      EXPECT_EQ(r.weights_matched, 0);
      EXPECT_EQ(r.transitions_matched, 0);
      EXPECT_EQ(r.weights_received, 0);
      // Two fresh stats periods later the replay has stored and rejected nothing.
      ASSERT_TRUE(replay_until([](const msg::ReplayStats&) { return true; }, 10s));
      ASSERT_TRUE(replay_until([](const msg::ReplayStats&) { return true; }, 10s));
      EXPECT_EQ(rs.inserted(), 0u);
      EXPECT_EQ(rs.rejected(), 0u);
    }

    // Control: the same writes from a legitimate actor identity are stored, exactly.
    {
      Participant legit(options("skyforge_actor_98", "good", "actor"));
      TopicWriter<msg::TransitionBatch> tx(legit);
      TopicReader<msg::PolicyWeights> w(legit);
      ASSERT_TRUE(tx.wait_for_readers(1, 30s)) << "a legitimate actor identity did not match the replay";
      for (std::uint64_t k = 0; k < 3; ++k) ASSERT_EQ(tx.write(testing::make_batch(98, k, 64)), WriteResult::kOk);
      ASSERT_TRUE(tx.wait_for_acks(10s));
      EXPECT_TRUE(replay_until([](const msg::ReplayStats& s) { return s.inserted() == 3u * 64u; }, 20s))
          << "replay inserted " << rs.inserted() << ", expected 192";
      EXPECT_EQ(rs.rejected(), 0u);
      msg::PolicyWeights got;
      EXPECT_TRUE(w.take(got, 20s)) << "a legitimate actor identity did not get the (transient-local) weights";
      EXPECT_EQ(got.version(), 7u);

      // (b) An actor identity may not publish weights or the stage: the writer is refused.
      bool weights_denied = false, stage_denied = false;
      try {
        TopicWriter<msg::PolicyWeights> forged(legit);
        // Not refused: then it must at least not be heard (measured, reported below).
        forged.write(weights(999));
        std::this_thread::sleep_for(3s);
        ADD_FAILURE() << "an actor identity created a weights writer; matched readers: " << forged.matched();
      } catch (const DdsError& e) {
        weights_denied = true;
        std::printf("actor identity, weights writer: refused (%s)\n", e.what());
      }
      try {
        TopicWriter<msg::CurriculumStage> forged(legit);
      } catch (const DdsError&) {
        stage_denied = true;
      }
      EXPECT_TRUE(weights_denied);
      EXPECT_TRUE(stage_denied);
    }
    // A monitor identity may only subscribe.
    EXPECT_THROW(TopicWriter<msg::ActorStats> w(observer), DdsError);
    EXPECT_THROW(TopicWriter<msg::TransitionBatch> w(observer), DdsError);
    EXPECT_THROW(TopicReader<msg::SampleBatch> r(observer), DdsError);

    // The actor process still flies the learner's version 7 and received exactly one message.
    ASSERT_TRUE(actor_until([](const msg::ActorStats&) { return true; }, 10s));
    ASSERT_TRUE(actor_until([](const msg::ActorStats&) { return true; }, 10s));
    EXPECT_EQ(as.policy_version(), 7u);
    EXPECT_EQ(as.weights_received(), 1u);
    EXPECT_EQ(as.weights_rejected(), 0u);

    std::printf("authentication callbacks at a member over the whole test: %d unauthorized, %d authorized\n",
                auth.unauthorized.load(), auth.authorized.load());
    note_mapped("self");
    note_mapped(std::to_string(actor.pid));
    note_mapped(std::to_string(replay.pid));
  }

  EXPECT_EQ(stop(actor), 0) << read_file(tmp_ / "actor.log");
  EXPECT_EQ(stop(replay), 0) << read_file(tmp_ / "replay.log");
  const std::string actor_log = read_file(tmp_ / "actor.log");
  EXPECT_NE(actor_log.find("first policy, version 7"), std::string::npos) << actor_log;
  EXPECT_EQ(actor_log.find("version 999"), std::string::npos) << actor_log;
  std::printf("shared-memory files of this test's processes: %zu while running\n", g_ours.size());
  EXPECT_FALSE(g_ours.empty()) << "no /dev/shm files noted: the check below would be empty";
  for (const auto& f : shm_files()) {
    if (!shm_before.count(f)) {
      EXPECT_FALSE(ours(f, domain_)) << "left behind: /dev/shm/" << f;
    }
  }
}

TEST_F(SecurityReject, ClearErrorsForMissingAndMismatchedFiles) {
  // A missing file is named.
  fs::remove(tmp_ / "good" / "monitor" / "key.pem");
  try {
    Participant p(options("skyforge_monitor", "good", "monitor"));
    ADD_FAILURE() << "a participant was created without its private key";
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("monitor/key.pem"), std::string::npos) << e.what();
  }
  EXPECT_THROW(security_properties((tmp_ / "good").string(), "pilot"), DdsError);
  EXPECT_THROW(security_properties((tmp_ / "nowhere").string(), "actor"), DdsError);
  // An identity from another CA with this deployment's CA: the plugins refuse it.
  fs::copy_file(tmp_ / "rogue" / "actor" / "cert.pem", tmp_ / "good" / "actor" / "cert.pem",
                fs::copy_options::overwrite_existing);
  fs::copy_file(tmp_ / "rogue" / "actor" / "key.pem", tmp_ / "good" / "actor" / "key.pem",
                fs::copy_options::overwrite_existing);
  try {
    Participant p(options("skyforge_actor_0", "good", "actor"));
    ADD_FAILURE() << "a participant was created with an identity from another CA";
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("rejected the files"), std::string::npos) << e.what();
  }
}

// The value of property `key` in `props` ("" if absent).
std::string property(const std::vector<std::pair<std::string, std::string>>& props, const std::string& key) {
  for (const auto& [k, v] : props)
    if (k == key) return v;
  return "";
}

TEST_F(SecurityReject, PerActorIdentityFallbackAndRevocationList) {
  const std::string good = (tmp_ / "good").string(), cert = "dds.sec.auth.builtin.PKI-DH.identity_certificate",
                    perm = "dds.sec.access.builtin.Access-Permissions.permissions",
                    crl = "dds.sec.auth.builtin.PKI-DH.identity_crl";
  const auto security_sh = [&](const std::string& args) {
    const std::string cmd = std::string(SKYFORGE_SECURITY_SH) + " " + good + " --days 2 " + args + " > " +
                            (tmp_ / "per_actor.log").string() + " 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << ":\n" << read_file(tmp_ / "per_actor.log");
  };
  security_sh("--actors 1");
  // Actor 0 has its own directory; actor 5 has none and falls back to the shared actor/.
  auto props = security_properties(good, "actor", "actor_0");
  EXPECT_EQ(property(props, cert), "file://" + good + "/actor_0/cert.pem");
  EXPECT_EQ(property(props, perm), "file://" + good + "/actor_0/permissions.p7s");
  EXPECT_EQ(security_identity(good, "actor", "actor_5"), "actor");
  EXPECT_EQ(property(security_properties(good, "actor", "actor_5"), cert), "file://" + good + "/actor/cert.pem");
  EXPECT_EQ(property(props, crl), "") << "a revocation list before anything was revoked";
  // An own directory that lacks a file is an error, never a silent switch to actor/.
  fs::copy(tmp_ / "good" / "actor_0", tmp_ / "actor_0_copy");
  fs::remove(tmp_ / "good" / "actor_0" / "key.pem");
  try {
    security_properties(good, "actor", "actor_0");
    ADD_FAILURE() << "actor_0/ without its key fell back to another identity";
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("actor_0/key.pem"), std::string::npos) << e.what();
  }
  fs::copy_file(tmp_ / "actor_0_copy" / "key.pem", tmp_ / "good" / "actor_0" / "key.pem");
  // Revoked: every process loads the list, and the revoked identity itself cannot start.
  security_sh("--revoke-actor 0");
  props = security_properties(good, "replay");
  EXPECT_EQ(property(props, crl), "file://" + good + "/identity_crl.pem");
  fs::copy(tmp_ / "actor_0_copy", tmp_ / "good" / "actor_0");
  auto opt = options("skyforge_actor_0", "good", "actor");
  opt.identity = "actor_0";
  try {
    Participant p(opt);
    ADD_FAILURE() << "a participant was created with a revoked identity";
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("rejected the files"), std::string::npos) << e.what();
  }
  opt.identity = "actor_5";  // the shared actor/ is not revoked
  EXPECT_NO_THROW(Participant p(opt));
}

}  // namespace
}  // namespace skyforge::dds
