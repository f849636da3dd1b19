// rogue_hijack: the attacks an outsider on the domain found, each sent from a
// separate participant into a real run (skyforge_replay, skyforge_learner, two skyforge_actor
// processes on an isolated domain, plain mode), which must then finish by itself:
//   1. schedule inflation: a well-formed TransitionBatch of 64 transitions claiming 100000 ended
//      episodes (rejected and counted: episodes > count), and one claiming 64 (as many as it
//      has, so valid: stored, but its PER_EPISODE updates are capped at
//      distributed.max_updates_per_transition x 64 and counted in capped_batches);
//   2. hijack: PolicyWeights carrying the learner's own instance id (read off the topic) and
//      version 2^39 with an all-zero policy, and a forged CurriculumStage: both actors ignore
//      them (they bound to the learner's participant) and count them (foreign_messages);
//   3. control: a SampleRequest and a PriorityUpdate for a slot beyond the replay's size from
//      the rogue: ignored and counted by the replay (foreign_messages), which keeps serving.
// Then the learner reaches trainer.total_steps and exits 0 on its own, every actor flew only
// the learner's policies (never the forged version) in stage 0, and all processes stop cleanly.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "rogue_util.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/topics.h"
#include "skyforge/idl/skyforgePubSubTypes.h"

namespace skyforge::dds {
namespace {

using namespace std::chrono_literals;
using clock_type = std::chrono::steady_clock;
using rogue::Child;

constexpr std::uint64_t kForgedVersion = 1ull << 39;
// Inside a predicate: a failed write fails the test and ends the wait.
#define ASSERT_EQ_OR_FALSE(write)                                      \
  do {                                                                 \
    const auto rc_ = (write);                                          \
    EXPECT_EQ(rc_, WriteResult::kOk);                                  \
    if (rc_ != WriteResult::kOk) return false;                         \
  } while (0)
constexpr std::uint32_t kRogueActor = 201;

msg::TransitionBatch forged_batch(std::uint32_t obs_dim, std::uint64_t seq, std::uint32_t episodes) {
  const std::uint32_t n = 64;
  msg::TransitionBatch b;
  b.schema_version(msg::TYPES_VERSION);
  b.actor_id(kRogueActor);
  b.seq(seq);
  b.count(n);
  b.obs_dim(obs_dim);
  b.action_dim(3);
  b.obs().assign(static_cast<std::size_t>(n) * obs_dim, 0.1f);
  b.next_obs().assign(static_cast<std::size_t>(n) * obs_dim, 0.1f);
  b.action().assign(static_cast<std::size_t>(n) * 3, 0.0f);
  b.reward().assign(n, 0.0f);
  b.done().assign(n, 0);
  b.episodes(episodes);
  return b;
}

TEST(RogueHijack, ARunFinishesByItselfUnderScheduleInflationWeightsHijackAndForeignControl) {
  const int domain = 20 + static_cast<int>((::getpid() + 57) % 200);
  char tmpl[] = "/tmp/skyforge_hijack_XXXXXX";
  ASSERT_NE(::mkdtemp(tmpl), nullptr);
  const std::string tmp = tmpl;
  const std::vector<std::string> common = {
      "--domain", std::to_string(domain), "--qos", SKYFORGE_QOS_FILE, "--config",
      SKYFORGE_SOURCE_DIR "/deploy/configs/td3_small.pbtxt",
      "--set", "distributed { num_actors: 2 stats_period_s: 0.2 }",
      "--set", "schedule { mode: PER_EPISODE }",  // the mode whose updates ended episodes drive
      "--set", "replay { prioritized: true capacity: 200000 min_size_to_sample: 500 }",
      "--set", "curriculum { enabled: false start_stage: 0 }",
      "--set", "trainer { total_steps: 60000 eval_interval_steps: 100000000 checkpoint_interval_steps: 100000000 }",
      "--log-level", "info"};
  auto with = [&](std::vector<std::string> head, const std::vector<std::string>& tail = {}) {
    head.insert(head.end(), common.begin(), common.end());
    head.insert(head.end(), tail.begin(), tail.end());
    return head;
  };
  rogue::ShmSweeper own;  // this process's participant's files (Fast DDS sometimes leaves its port file)
  rogue::ShmSweeper sweep;
  Child replay, learner, actor0, actor1;
  ASSERT_NO_FATAL_FAILURE(rogue::spawn(replay, with({SKYFORGE_REPLAY_BIN}), tmp + "/replay.log"));
  ASSERT_NO_FATAL_FAILURE(rogue::spawn(learner, with({SKYFORGE_LEARNER_BIN}, {"--run-dir", tmp + "/run"}),
                                       tmp + "/learner.log"));
  ASSERT_NO_FATAL_FAILURE(rogue::spawn(actor0, with({SKYFORGE_ACTOR_BIN}, {"--actor-id", "0"}), tmp + "/actor_0.log"));
  ASSERT_NO_FATAL_FAILURE(rogue::spawn(actor1, with({SKYFORGE_ACTOR_BIN}, {"--actor-id", "1"}), tmp + "/actor_1.log"));
  auto logs = [&] {
    return "\n--- replay ---\n" + rogue::read_file(replay.log) + "\n--- learner ---\n" + rogue::read_file(learner.log) +
           "\n--- actor 0 ---\n" + rogue::read_file(actor0.log);
  };
  auto remember_shm = [&] {
    for (const Child* c : {&replay, &learner, &actor0, &actor1})
      if (c->pid > 0) rogue::add_shm_files(c->pid, sweep.files);
  };

  {
    DomainOptions o;
    o.domain_id = domain;
    o.profiles_file = SKYFORGE_QOS_FILE;
    o.name = "rogue_hijacker";
    Participant p(o);
    TopicReader<msg::ReplayStats> replay_stats(p);
    TopicReader<msg::ActorStats> actor_stats(p);
    TopicReader<msg::PolicyWeights> weights_in(p);

    // The run's state as the rogue sees it: the newest ReplayStats and each actor's ActorStats;
    // what every actor ever reported (forged version or stage seen = failure).
    msg::ReplayStats rs;
    std::map<std::uint32_t, msg::ActorStats> actors;
    bool forged_flown = false, forged_stage = false;
    auto poll = [&](std::chrono::milliseconds wait) {
      msg::ActorStats as;
      while (actor_stats.take(as, wait)) {
        wait = 0ms;
        forged_flown |= as.policy_version() >= kForgedVersion;
        forged_stage |= as.stage() != 0;
        actors[as.actor_id()] = as;
      }
      msg::ReplayStats r;
      while (replay_stats.take(r, 0ms)) rs = r;
    };
    auto wait_until = [&](const std::function<bool()>& pred, std::chrono::seconds timeout) {
      const auto deadline = clock_type::now() + timeout;
      while (clock_type::now() < deadline) {
        poll(100ms);
        if (pred()) return true;
      }
      return false;
    };
    auto both_actors = [&](const std::function<bool(const msg::ActorStats&)>& pred) {
      return actors.size() == 2 && pred(actors[0]) && pred(actors[1]);
    };

    // The run is up: both actors fly a learner policy, the replay stores and serves, and holds
    // 100 x 128 transitions, so that an ended episode pays the full epochs x max_minibatches
    // (300) updates: 64 claimed episodes would add 19,200, over the cap of 100 x 64 whatever
    // the replay size, while the actors' own batches (32 transitions, at most a few ended
    // episodes) stay under theirs.
    ASSERT_TRUE(wait_until([&] {
      return both_actors([](const auto& s) { return s.policy_version() > 0; }) && rs.updates_served() > 0 &&
             rs.size() >= 12800;
    }, 90s)) << "the run did not come up" << logs();
    msg::PolicyWeights real;
    ASSERT_TRUE(weights_in.take(real, 10s)) << "no weights from the learner on the topic";
    const std::uint32_t obs_dim = static_cast<std::uint32_t>(real.layer_sizes()[0]);
    remember_shm();
    rogue::add_shm_files(::getpid(), own.files);

    // ---- 1: schedule inflation ----
    TopicWriter<msg::TransitionBatch> tx(p);
    ASSERT_TRUE(tx.wait_for_readers(1, 10s));
    poll(0ms);
    const msg::ReplayStats before = rs;
    ASSERT_EQ(tx.write(forged_batch(obs_dim, 0, 100000)), WriteResult::kOk);
    ASSERT_EQ(tx.write(forged_batch(obs_dim, 1, 64)), WriteResult::kOk);
    ASSERT_TRUE(tx.wait_for_acks(10s));
    EXPECT_TRUE(wait_until([&] { return rs.rejected() >= before.rejected() + 1 && rs.capped_batches() >= 1; }, 20s))
        << "rejected " << before.rejected() << " -> " << rs.rejected() << ", capped " << rs.capped_batches();
    EXPECT_EQ(rs.rejected(), before.rejected() + 1) << "only the batch claiming 100000 episodes is invalid";
    const std::uint64_t scheduled_jump = rs.updates_scheduled() - before.updates_scheduled();
    // Uncapped, the batch of 64 claimed episodes alone would have added 19,200 (at most a few
    // hundred come from the actors in the moment this took).
    EXPECT_LT(scheduled_jump, 19200u) << "the forged batch's updates were not capped";
    std::printf("attack 1: episodes=100000 batch rejected (rejected %llu -> %llu); episodes=64 batch stored with its "
                "updates capped (capped_batches %llu); scheduled %llu -> %llu (+%llu, of which the cap allows the "
                "forged batch at most 6400); the unpatched replay would have added 30,000,000 and 19,200\n",
                static_cast<unsigned long long>(before.rejected()), static_cast<unsigned long long>(rs.rejected()),
                static_cast<unsigned long long>(rs.capped_batches()),
                static_cast<unsigned long long>(before.updates_scheduled()),
                static_cast<unsigned long long>(rs.updates_scheduled()), static_cast<unsigned long long>(scheduled_jump));

    // ---- 2: weights and stage hijack with the learner's own instance id ----
    TopicWriter<msg::PolicyWeights> weights_out(p);
    TopicWriter<msg::CurriculumStage> stage_out(p);
    msg::PolicyWeights forged;
    forged.schema_version(msg::TYPES_VERSION);
    forged.version(kForgedVersion);
    forged.instance(real.instance());
    forged.layer_sizes({static_cast<std::int32_t>(obs_dim), 8, 3});
    forged.output_activation(1);
    forged.params().assign(8 * (obs_dim + 1) + 3 * 9, 0.0f);  // an all-zero policy
    forged.norm_mean().assign(obs_dim, 0.0);
    forged.norm_std().assign(obs_dim, 1.0);
    msg::CurriculumStage stage;
    stage.schema_version(msg::TYPES_VERSION);
    stage.stage(3);
    stage.name("C4_disturbances");
    ASSERT_TRUE(weights_out.wait_for_readers(2, 10s));
    ASSERT_TRUE(stage_out.wait_for_readers(2, 10s));
    // The weights topic keeps the newest sample only, and the learner publishes every few
    // milliseconds: a single forged sample can be overwritten before an actor takes it (then
    // it is neither applied nor counted). Sent ten times, 20 ms apart, some reach each actor.
    for (int k = 0; k < 10; ++k) {
      ASSERT_EQ(weights_out.write(forged), WriteResult::kOk);
      std::this_thread::sleep_for(20ms);
    }
    ASSERT_EQ(stage_out.write(stage), WriteResult::kOk);
    EXPECT_TRUE(wait_until([&] { return both_actors([](const auto& s) { return s.foreign_messages() >= 2 && s.foreign_writers() == 1; }); }, 20s))
        << "actor 0 foreign " << actors[0].foreign_messages() << ", actor 1 foreign " << actors[1].foreign_messages();

    // ---- 3: foreign control messages to the replay ----
    TopicWriter<msg::SampleRequest> requests(p);
    TopicWriter<msg::PriorityUpdate> priorities(p);
    ASSERT_TRUE(requests.wait_for_readers(1, 10s));
    ASSERT_TRUE(priorities.wait_for_readers(1, 10s));
    msg::SampleRequest req;
    req.schema_version(msg::TYPES_VERSION);
    req.request_id(1);
    req.batch_size(256);
    req.num_batches(64);
    msg::PriorityUpdate pu;
    pu.schema_version(msg::TYPES_VERSION);
    pu.replay_instance(0);
    pu.index({199999});  // below the capacity (valid), far beyond the size
    pu.generation({0});
    pu.priority({1e9});
    // (A volatile reader drops what was written before it matched the writer, which can be after
    // the writer matched it: both are written again every 200 ms until the replay has seen them.)
    const std::uint64_t served_then = rs.updates_served();
    EXPECT_TRUE(wait_until([&] {
      ASSERT_EQ_OR_FALSE(requests.write(req));
      ASSERT_EQ_OR_FALSE(priorities.write(pu));
      std::this_thread::sleep_for(100ms);
      return rs.foreign_messages() >= 2 && rs.foreign_writers() == 1 && rs.updates_served() > served_then + 100;
    }, 20s))
        << "replay foreign " << rs.foreign_messages() << " from " << rs.foreign_writers() << " writers, rejected "
        << rs.rejected() << ", served " << served_then << " -> " << rs.updates_served();

    // Everything above must have happened while the learner ran: once it is gone, the next
    // participant to send is taken as its successor (a restarted learner), by design.
    ASSERT_EQ(::waitpid(learner.pid, nullptr, WNOHANG), 0) << "the learner finished before the attacks were checked";

    // ---- the run finishes by itself ----
    const auto t_wait = clock_type::now();
    int status = -1;
    while (status == -1 && clock_type::now() - t_wait < 150s) {
      poll(100ms);
      remember_shm();
      status = rogue::wait_exit(learner, 0ms);
    }
    ASSERT_NE(status, -1) << "the learner did not finish within 150 s of the attacks" << logs();
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "learner wait status " << status << logs();
    poll(300ms);
    EXPECT_FALSE(forged_flown) << "an actor flew the forged policy";
    EXPECT_FALSE(forged_stage) << "an actor ran a stage other than 0";
    std::printf("attack 2: forged weights (learner's instance, version 2^39) and stage 3: actor 0 foreign_messages %llu "
                "(writers %u), actor 1 %llu (writers %u); policy versions at the end %llu and %llu, stage 0 throughout\n",
                static_cast<unsigned long long>(actors[0].foreign_messages()), actors[0].foreign_writers(),
                static_cast<unsigned long long>(actors[1].foreign_messages()), actors[1].foreign_writers(),
                static_cast<unsigned long long>(actors[0].policy_version()),
                static_cast<unsigned long long>(actors[1].policy_version()));
    std::printf("attack 3: foreign sample request and priority update: replay foreign_messages %llu (writers %u), "
                "served %llu updates in all; learner finished by itself %.1f s after the attacks\n",
                static_cast<unsigned long long>(rs.foreign_messages()), rs.foreign_writers(),
                static_cast<unsigned long long>(rs.updates_served()),
                std::chrono::duration<double>(clock_type::now() - t_wait).count());
  }
  rogue::stop(actor0, "actor 0");
  rogue::stop(actor1, "actor 1");
  rogue::stop(replay, "replay");
  const std::string rlog = rogue::read_file(replay.log);
  EXPECT_EQ(rlog.find("serve thread failed"), std::string::npos) << rlog;
  EXPECT_NE(rlog.find("replay server stopping"), std::string::npos) << rlog;
  for (const auto& f : sweep.files) {
    std::error_code ec;
    EXPECT_FALSE(std::filesystem::exists(f, ec)) << "left behind: " << f;
  }
  if (!::testing::Test::HasFailure()) std::filesystem::remove_all(tmp);
  else std::printf("logs kept in %s\n", tmp.c_str());
}

}  // namespace
}  // namespace skyforge::dds
