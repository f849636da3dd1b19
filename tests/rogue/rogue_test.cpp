// rogue_publisher: a rogue DDS participant against the real server processes. Spawns
// skyforge_replay and one skyforge_actor on an isolated domain, then, from this separate
// process:
//   1. publishes on skyforge/transitions good batches interleaved with bad ones (wrong schema
//      version, dimensions, array sizes, NaN/Inf, absurd magnitudes, out-of-range actions and
//      done flags, empty and oversized batches) and byte-level garbage (a second participant
//      registers a TopicDataType under the real type name "skyforge::msg::TransitionBatch" whose
//      serialize() writes random, truncated, bit-flipped or wrongly encapsulated bytes). From
//      skyforge/replay_stats: every bad batch is rejected and counted (undecodable ones too,
//      through Reader::undecodable), every good one is stored (inserted and size exact); from
//      skyforge/replay_flow: the last seq stored for the rogue id is the last good one; from a
//      SampleRequest (as the learner would send): every sampled transition is a good one (bad
//      batches carry a marker action value that never appears in good ones); the replay log
//      warns at most about once a second.
//   2. publishes weights on skyforge/policy_weights: one good policy (version 5), then wrong
//      layer shapes, a params/architecture mismatch, NaN and absurd params, a wrong schema
//      version, absurd and zero normaliser std, a NaN normaliser mean, an unknown output
//      activation and garbage bytes, all with higher versions. From skyforge/actor_stats and the
//      actor log: each bad message is rejected and counted (weights_rejected), the
//      actor keeps version 5 and keeps flying and publishing transitions (the replay stores
//      them), and a later good policy (version 9) is still applied.
// dds_transport covers the validator in-process and dds_replay_server a few bad batches from a
// well-behaved writer; this is the separate hostile process at byte level, against the real
// binaries. Both processes are stopped with SIGTERM (exit 0) and must leave no shared-memory
// files (the files they mapped are found through /proc/PID/maps and removed if left).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../dds/batch_util.h"
#include "../dds/child_util.h"
#include "rogue_util.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/topics.h"
#include "skyforge/dds/validate.h"
#include "skyforge/idl/skyforgePubSubTypes.h"

extern char** environ;

namespace skyforge::dds {
namespace {

using namespace std::chrono_literals;
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using clock_type = std::chrono::steady_clock;
using rogue::Child;
using rogue::ShmSweeper;
using rogue::add_shm_files;
using rogue::count_lines;
using rogue::read_file;
using rogue::spawn;
using rogue::stop;

constexpr std::uint32_t kRogueId = 200;      // the rogue's actor id (the real actor is 0)
constexpr float kBadMarker = 0.25f;          // action value of every bad batch; good ones use 0.5
constexpr std::uint32_t kGoodBatches = 60;   // of 64 transitions each

// ---- the garbage type: same name and key kind as a real type, arbitrary bytes on the wire ----

struct Bytes {
  std::uint32_t key = 0;
  std::vector<unsigned char> data;  // the whole serialized payload, encapsulation header included
};

class GarbageType : public fdds::TopicDataType {
 public:
  explicit GarbageType(const char* real_name) {
    setName(real_name);
    m_typeSize = 1u << 20;
    m_isGetKeyDefined = true;  // the real types are keyed (actor_id) or not: matching needs the same kind
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    const auto* b = static_cast<Bytes*>(data);
    if (b->data.size() > payload->max_size) return false;
    std::memcpy(payload->data, b->data.data(), b->data.size());
    payload->length = static_cast<std::uint32_t>(b->data.size());
    payload->encapsulation = CDR_LE;
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t*, void*) override { return false; }  // never read
  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<std::uint32_t>(static_cast<Bytes*>(data)->data.size()); };
  }
  void* createData() override { return new Bytes(); }
  void deleteData(void* data) override { delete static_cast<Bytes*>(data); }
  bool getKey(void* data, rtps::InstanceHandle_t* handle, bool) override {
    // As the generated code: the key (actor_id) big-endian in the first bytes of the handle.
    const std::uint32_t k = static_cast<Bytes*>(data)->key;
    for (std::size_t i = 0; i < 16; ++i) handle->value[i] = 0;
    handle->value[0] = static_cast<rtps::octet>(k >> 24);
    handle->value[1] = static_cast<rtps::octet>(k >> 16);
    handle->value[2] = static_cast<rtps::octet>(k >> 8);
    handle->value[3] = static_cast<rtps::octet>(k);
    return true;
  }
};
struct GarbageTransitionType : GarbageType {
  GarbageTransitionType() : GarbageType("skyforge::msg::TransitionBatch") {}
};
struct GarbageWeightsType : GarbageType {
  GarbageWeightsType() : GarbageType("skyforge::msg::PolicyWeights") { m_isGetKeyDefined = false; }
};

// The real serialization of a sample (what a well-behaved writer puts on the wire).
template <class PubSub, class T>
std::vector<unsigned char> serialize(const T& sample) {
  PubSub type;
  T copy = sample;
  rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&copy)());
  EXPECT_TRUE(type.serialize(&copy, &payload));
  return {payload.data, payload.data + payload.length};
}

// What the receiving process will make of `bytes`: nullopt if it does not deserialize (dropped
// by SafeType), else the decoded sample.
template <class PubSub, class T>
std::optional<T> decode(const std::vector<unsigned char>& bytes) {
  SafeType<PubSub> type;
  rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size() + 8));
  std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<std::uint32_t>(bytes.size());
  T out;
  if (!type.deserialize(&payload, &out)) return std::nullopt;
  return out;
}

// Garbage payloads derived from a valid serialization `base` (the k-th of 8 kinds of corruption;
// some decode into invalid samples, most do not decode at all).
std::vector<unsigned char> garbage(const std::vector<unsigned char>& base, int k, std::mt19937& rng) {
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<unsigned char> out;
  switch (k % 8) {
    case 0:  // random bytes of a plausible size
      out.resize(std::uniform_int_distribution<std::size_t>(1, 4096)(rng));
      for (auto& c : out) c = static_cast<unsigned char>(byte(rng));
      break;
    case 1:  // a valid CDR little-endian header, then random bytes
      out.resize(std::uniform_int_distribution<std::size_t>(8, 4096)(rng));
      for (auto& c : out) c = static_cast<unsigned char>(byte(rng));
      out[0] = 0x00, out[1] = 0x01, out[2] = 0x00, out[3] = 0x00;
      break;
    case 2:  // truncated: a valid serialization cut anywhere before its last array ends
      out.assign(base.begin(), base.begin() + static_cast<std::ptrdiff_t>(std::uniform_int_distribution<std::size_t>(
                                                   1, base.size() / 2)(rng)));
      break;
    case 3:  // an unknown encapsulation kind in front of valid data (threw through deserialize once)
      out = base;
      out[0] = 0x7f, out[1] = static_cast<unsigned char>(byte(rng));
      break;
    case 4: {  // a sequence length in the fixed header blown up (the first sequence's length word)
      out = base;
      for (std::size_t i = 4; i + 4 <= out.size() && i < 80; i += 4) out[i + 3] = static_cast<unsigned char>(0x40 | byte(rng));
      break;
    }
    case 5:  // a few random bit flips anywhere, and a random length
      out = base;
      for (int f = 0; f < 16; ++f)
        out[std::uniform_int_distribution<std::size_t>(0, out.size() - 1)(rng)] ^= static_cast<unsigned char>(1 << (f % 8));
      out.resize(std::uniform_int_distribution<std::size_t>(1, out.size())(rng));
      break;
    case 6:  // decodes, but the first word (schema_version) is random
      out = base;
      for (std::size_t i = 4; i < 8; ++i) out[i] = static_cast<unsigned char>(byte(rng));
      break;
    default: {  // NaN bit patterns written over random aligned words of the second half
      out = base;
      for (int f = 0; f < 4; ++f) {
        const std::size_t at = std::uniform_int_distribution<std::size_t>(out.size() / 8, out.size() / 4 - 1)(rng) * 4;
        out[at] = 0xff, out[at + 1] = 0xff, out[at + 2] = 0xff, out[at + 3] = 0x7f;
      }
      break;
    }
  }
  return out;
}

// ---- messages ----

msg::TransitionBatch good_batch(std::uint64_t seq) {
  auto b = testing::make_batch(kRogueId, seq, 64);
  b.episodes(1);  // so that the replay's schedule owes updates and serves our SampleRequest
  return b;
}

// The k-th kind of decodable bad batch (every one carries the marker action).
msg::TransitionBatch bad_batch(std::uint64_t seq, int k) {
  const std::uint32_t n = k % 13 == 11 ? 65537u : 64u;  // oversized: over TransitionLimits::max_count
  auto b = testing::make_batch(kRogueId, seq, n);
  b.action().assign(static_cast<std::size_t>(n) * 3, kBadMarker);
  b.episodes(1);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  switch (k % 13) {
    case 0: b.schema_version(1); break;
    case 1: b.schema_version(msg::TYPES_VERSION + 1); break;
    case 2:  // 12-dimensional observations, arrays consistent with it
      b.obs_dim(12);
      b.obs().resize(64 * 12);
      b.next_obs().resize(64 * 12);
      break;
    case 3: b.action_dim(4); b.action().assign(64 * 4, kBadMarker); break;
    case 4: b.obs()[100] = nan; break;
    case 5: b.next_obs()[3] = -inf; break;
    case 6: b.reward()[9] = nan; break;
    case 7: b.obs()[0] = 3e8f; break;               // absurd position
    case 8: b.reward()[1] = -1e30f; break;           // absurd reward
    case 9: b.action()[5] = 7.0f; break;             // outside [-1, 1]
    case 10:  // empty
      b.count(0);
      b.obs().clear(), b.next_obs().clear(), b.action().clear(), b.reward().clear(), b.done().clear();
      break;
    case 11: break;  // oversized (n above)
    default:         // count that the arrays do not have, and a done flag of 2
      b.count(63);
      b.done()[0] = 2;
      break;
  }
  return b;
}

msg::PolicyWeights good_weights(std::uint64_t version) {
  msg::PolicyWeights w;
  w.schema_version(msg::TYPES_VERSION);
  w.version(version);
  w.layer_sizes({13, 32, 32, 3});
  w.output_activation(1);
  const std::size_t params = 32 * 14 + 32 * 33 + 3 * 33;
  std::mt19937 rng(static_cast<unsigned>(version));
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  w.params().resize(params);
  for (auto& p : w.params()) p = u(rng);
  w.norm_mean().assign(13, 0.0);
  w.norm_std().assign(13, 1.0);
  return w;
}

struct BadWeights {
  const char* what;
  std::function<void(msg::PolicyWeights&)> corrupt;
};
const std::vector<BadWeights>& bad_weights() {
  static const std::vector<BadWeights> kinds = {
      {"wrong input size", [](auto& w) { w.layer_sizes({12, 32, 32, 3}); }},
      {"wrong output size", [](auto& w) { w.layer_sizes({13, 32, 32, 4}); }},
      {"params do not match the architecture", [](auto& w) { w.params().pop_back(); }},
      {"a zero layer", [](auto& w) { w.layer_sizes({13, 0, 32, 3}); }},
      {"NaN params", [](auto& w) { w.params()[17] = std::numeric_limits<float>::quiet_NaN(); }},
      {"absurd params", [](auto& w) { w.params()[3] = 1e20f; }},
      {"wrong schema version", [](auto& w) { w.schema_version(msg::TYPES_VERSION + 7); }},
      {"absurd normaliser std", [](auto& w) { w.norm_std()[4] = 1e12; }},
      {"zero normaliser std", [](auto& w) { w.norm_std()[0] = 0.0; }},
      {"NaN normaliser mean", [](auto& w) { w.norm_mean()[2] = std::nan(""); }},
      {"normaliser of the wrong size", [](auto& w) { w.norm_std().pop_back(); }},
      {"unknown output activation", [](auto& w) { w.output_activation(9); }},
  };
  return kinds;
}

// ---- the test ----

TEST(Rogue, ReplayAndActorRejectEverythingARogueParticipantSends) {
  // Over shared memory (not the default UDP): the check at the end that a clean stop leaves
  // none of the children's /dev/shm files needs children that make some.
  constexpr const char* kShmProfile = "skyforge_local_shm";
  const int domain = 20 + static_cast<int>((::getpid() + 131) % 200);
  const std::string dom = std::to_string(domain);
  char tmpl[] = "/tmp/skyforge_rogue_XXXXXX";
  ASSERT_NE(::mkdtemp(tmpl), nullptr);
  const std::string tmp = tmpl;
  // The paper arm under td3_small: the good batches and weights below have its 13 observations.
  const std::vector<std::string> common = {
      "--domain", dom, "--qos", SKYFORGE_QOS_FILE, "--profile", kShmProfile,
      "--config", SKYFORGE_SOURCE_DIR "/deploy/configs/td3_small.pbtxt", "--set", "arm: PAPER",
      "--set", "distributed { num_actors: 1 stats_period_s: 0.1 max_update_backlog: 0 }",
      "--set", "replay { capacity: 20000 min_size_to_sample: 100 }", "--set", "schedule { warmup_steps: 0 }",
      "--log-level", "info"};
  auto with = [&](std::vector<std::string> head, const std::vector<std::string>& tail) {
    head.insert(head.end(), common.begin(), common.end());
    head.insert(head.end(), tail.begin(), tail.end());
    return head;
  };
  ShmSweeper own;  // this process's participants' files (Fast DDS sometimes leaves a port file)
  ShmSweeper sweep;
  std::set<std::string>& child_shm = sweep.files;
  Child replay, actor;
  ASSERT_NO_FATAL_FAILURE(spawn(replay, with({SKYFORGE_REPLAY_BIN}, {}), tmp + "/replay.log"));
  // No learner: the actor waits for our first weights (warm-up 0) and publishes only while a
  // learner-like episode reader is matched, which this test creates in part 2.
  ASSERT_NO_FATAL_FAILURE(spawn(actor, with({SKYFORGE_ACTOR_BIN}, {"--actor-id", "0"}), tmp + "/actor.log"));

  {
    DomainOptions o;
    o.domain_id = domain;
    o.profiles_file = SKYFORGE_QOS_FILE;
    o.participant_profile = kShmProfile;
    o.name = "rogue";
    Participant p(o);
    o.name = "rogue_garbage";
    Participant g(o);  // the garbage types, under the real names (one type per name and participant)
    TopicWriter<msg::TransitionBatch> tx(p);
    Writer<Bytes, GarbageTransitionType> garbage_tx(g, kTransitionsTopic, "transitions_writer");
    TopicReader<msg::ReplayStats> replay_stats(p);
    TopicReader<msg::ReplayFlow> flows(p);
    TopicWriter<msg::SampleRequest> requests(p);
    TopicReader<msg::SampleBatch> samples(p);
    ASSERT_TRUE(tx.wait_for_readers(1, 30s)) << "the replay server did not come up: " << read_file(replay.log);
    ASSERT_TRUE(garbage_tx.wait_for_readers(1, 10s));
    ASSERT_TRUE(requests.wait_for_readers(1, 10s));
    add_shm_files(replay.pid, child_shm);
    add_shm_files(actor.pid, child_shm);

    msg::ReplayStats rs;
    auto wait_stats = [&](const std::function<bool(const msg::ReplayStats&)>& pred, std::chrono::seconds timeout) {
      const auto deadline = clock_type::now() + timeout;
      while (clock_type::now() < deadline)
        if (replay_stats.take(rs, 200ms) && pred(rs)) return true;
      return false;
    };

    // ---- part 1: transitions ----
    std::mt19937 rng(1234);
    const auto base = serialize<msg::TransitionBatchPubSubType>(bad_batch(0, 7));
    std::uint64_t seq = 0, last_good_seq = 0;
    std::uint64_t bad = 0, garbage_sent = 0, garbage_counted = 0, garbage_dropped = 0, garbage_valid_skipped = 0;
    const auto t_bad0 = clock_type::now();
    auto send = [&](const msg::TransitionBatch& b) {
      WriteResult r;
      while ((r = tx.write(b)) == WriteResult::kTimeout) {
      }
      ASSERT_EQ(r, WriteResult::kOk);
    };
    for (std::uint32_t k = 0; k < kGoodBatches; ++k) {
      last_good_seq = seq;
      send(good_batch(seq++));
      // After each good batch: two decodable bad ones and two garbage payloads.
      for (int j = 0; j < 2; ++j) {
        send(bad_batch(seq++, static_cast<int>(bad)));
        ++bad;
      }
      for (int j = 0; j < 2; ++j) {
        Bytes junk;
        junk.key = kRogueId;
        junk.data = garbage(base, static_cast<int>(garbage_sent), rng);
        // Predict what the replay makes of it. Garbage that happens to decode into a valid batch
        // would be data like any other (no validator can tell): not sent.
        if (auto d = decode<msg::TransitionBatchPubSubType, msg::TransitionBatch>(junk.data)) {
          if (!validate(*d, TransitionLimits{})) {
            ++garbage_valid_skipped;
            continue;
          }
          ++garbage_counted;
        } else {
          ++garbage_dropped;
        }
        ASSERT_EQ(garbage_tx.write(junk), WriteResult::kOk);
        ++garbage_sent;
      }
      std::this_thread::sleep_for(40ms);  // spread over ~2.5 s, to see the warnings' rate limit at work
    }
    ASSERT_TRUE(tx.wait_for_acks(30s));
    ASSERT_TRUE(garbage_tx.wait_for_acks(30s));
    const double bad_seconds = std::chrono::duration<double>(clock_type::now() - t_bad0).count();
    const std::uint64_t good_transitions = kGoodBatches * 64ull;
    // Undecodable payloads are counted too (Reader::undecodable: Fast DDS drops them in take()).
    const std::uint64_t expect_rejected = bad + garbage_counted + garbage_dropped;
    EXPECT_TRUE(wait_stats([&](const auto& s) { return s.inserted() == good_transitions && s.rejected() == expect_rejected; }, 20s))
        << "inserted " << rs.inserted() << " (expected " << good_transitions << "), rejected " << rs.rejected()
        << " (expected " << bad << " bad batches + " << garbage_counted << " decodable garbage + " << garbage_dropped
        << " undecodable)";
    EXPECT_EQ(rs.size(), good_transitions);
    // Nothing more trickles in later.
    std::this_thread::sleep_for(1s);
    ASSERT_TRUE(wait_stats([](const auto&) { return true; }, 5s));
    EXPECT_EQ(rs.inserted(), good_transitions);
    EXPECT_EQ(rs.rejected(), expect_rejected);
    std::printf("part 1: %llu good batches (%llu transitions) stored; %llu bad batches and %llu garbage payloads sent "
                "in %.2f s: %llu rejected (all %llu bad + %llu garbage that decoded + %llu garbage undecodable, "
                "counted from the reader), %llu garbage candidates skipped as they decoded into valid batches\n",
                static_cast<unsigned long long>(kGoodBatches), static_cast<unsigned long long>(good_transitions),
                static_cast<unsigned long long>(bad), static_cast<unsigned long long>(garbage_sent), bad_seconds,
                static_cast<unsigned long long>(rs.rejected()), static_cast<unsigned long long>(bad),
                static_cast<unsigned long long>(garbage_counted), static_cast<unsigned long long>(garbage_dropped),
                static_cast<unsigned long long>(garbage_valid_skipped));
    EXPECT_GT(garbage_dropped, 0u);
    EXPECT_GT(garbage_counted, 0u);

    // The replay's flow names our last good seq as the last one stored from us.
    msg::ReplayFlow f;
    bool flow_ok = false;
    for (int i = 0; i < 100 && !flow_ok; ++i)
      if (flows.take(f, 100ms))
        for (std::size_t j = 0; j < f.actor_id().size(); ++j)
          if (f.actor_id()[j] == kRogueId) flow_ok = f.last_seq()[j] == last_good_seq;
    EXPECT_TRUE(flow_ok) << "replay_flow never reported seq " << last_good_seq << " for actor " << kRogueId;

    // Sample what was stored, as the learner does: every transition must be from a good batch.
    ASSERT_TRUE(wait_stats([](const auto& s) { return s.updates_scheduled() >= 8; }, 10s))
        << "no updates scheduled: " << rs.updates_scheduled();
    msg::SampleRequest req;
    req.schema_version(msg::TYPES_VERSION);
    req.request_id(1);
    req.batch_size(256);
    req.num_batches(8);
    ASSERT_EQ(requests.write(req), WriteResult::kOk);
    msg::SampleBatch sb;
    ASSERT_TRUE(samples.take(sb, 10s)) << "no sample batch from the replay";
    ASSERT_EQ(sb.obs_dim(), 13u);
    const std::size_t n = static_cast<std::size_t>(sb.num_batches()) * sb.batch_size();
    ASSERT_GE(n, 256u);
    std::size_t foreign = 0;
    for (std::size_t i = 0; i < n; ++i) {
      bool ok = sb.done()[i] == 0.0f;
      for (int a = 0; a < 3; ++a) ok = ok && sb.action()[i * 3 + a] == 0.5f;
      for (int d = 0; d < 13; ++d) ok = ok && sb.next_obs()[i * 13 + d] == -sb.obs()[i * 13 + d] && std::isfinite(sb.obs()[i * 13 + d]);
      foreign += !ok;
    }
    EXPECT_EQ(foreign, 0u) << "of " << n << " sampled transitions, " << foreign << " are not from a good batch";
    std::printf("sampled %zu stored transitions: %zu not from a good batch\n", n, foreign);

    // The replay's warnings are rate-limited (the rate itself is tested on given times in
    // dds_reject_log; here only that the limit is in force: warned, but far fewer warnings than
    // rejections, however the replay's threads were scheduled).
    const std::string rlog = read_file(replay.log);
    const int warnings = count_lines(rlog, "rejected transition batch");
    std::printf("replay log: %d 'rejected transition batch' warnings for %llu rejections over %.2f s\n", warnings,
                static_cast<unsigned long long>(expect_rejected), bad_seconds);
    EXPECT_GE(warnings, 1) << "the rejections were not reported at all";
    EXPECT_LT(static_cast<std::uint64_t>(warnings) * 4, expect_rejected) << "the warnings are not rate-limited";
    // Nothing else floods the log either (Fast DDS's own messages on undecodable samples included).
    const int log_lines = count_lines(rlog, "\n");
    std::printf("replay log: %d lines in all after %llu bad and %llu garbage samples\n", log_lines,
                static_cast<unsigned long long>(bad), static_cast<unsigned long long>(garbage_sent));
    EXPECT_LT(log_lines, 20) << rlog;

    // ---- part 2: weights ----
    const std::uint64_t inserted_before_actor = rs.inserted();
    TopicWriter<msg::PolicyWeights> weights(p);
    Writer<Bytes, GarbageWeightsType> garbage_weights(g, kWeightsTopic, "latched_writer");
    TopicReader<msg::ActorStats> actor_stats(p);
    TopicReader<msg::EpisodeBatch> episodes(p);  // stands in for the learner's episode reader
    ASSERT_TRUE(weights.wait_for_readers(1, 10s));
    ASSERT_TRUE(garbage_weights.wait_for_readers(1, 10s));
    msg::ActorStats as;
    msg::EpisodeBatch eb;
    auto wait_actor = [&](const std::function<bool(const msg::ActorStats&)>& pred, std::chrono::seconds timeout) {
      const auto deadline = clock_type::now() + timeout;
      while (clock_type::now() < deadline) {
        while (episodes.take(eb, 0ms)) {
        }
        if (actor_stats.take(as, 100ms) && as.actor_id() == 0 && pred(as)) return true;
      }
      return false;
    };
    ASSERT_EQ(weights.write(good_weights(5)), WriteResult::kOk);
    ASSERT_TRUE(wait_actor([](const auto& s) { return s.policy_version() == 5 && s.env_steps() > 0; }, 20s))
        << "the actor did not fly policy 5: version " << as.policy_version() << ", steps " << as.env_steps();
    ASSERT_TRUE(wait_stats([&](const auto& s) { return s.inserted() > inserted_before_actor; }, 20s))
        << "the actor's transitions did not reach the replay";
    const std::uint64_t steps0 = as.env_steps(), inserted0 = rs.inserted();

    std::uint64_t version = 100, rejected_weights = 0;
    for (const auto& kind : bad_weights()) {
      auto w = good_weights(++version);
      kind.corrupt(w);
      ASSERT_TRUE(validate(w, 13, 3).has_value()) << kind.what << " is not invalid";
      ASSERT_EQ(weights.write(w), WriteResult::kOk);
      ASSERT_TRUE(weights.wait_for_acks(10s));
      ++rejected_weights;
      EXPECT_TRUE(wait_actor([&](const auto& s) { return s.weights_rejected() >= rejected_weights; }, 10s))
          << kind.what << ": weights_rejected " << as.weights_rejected() << ", expected " << rejected_weights;
      EXPECT_EQ(as.policy_version(), 5u) << "the actor applied " << kind.what;
    }
    // Garbage bytes on the weights topic (undecodable ones are dropped by the reader; any that
    // decode must be rejected by validation).
    const auto wbase = serialize<msg::PolicyWeightsPubSubType>(good_weights(++version));
    std::uint64_t wgarbage = 0, wgarbage_counted = 0;
    for (int k = 0; k < 24; ++k) {
      Bytes junk;
      junk.data = garbage(wbase, k, rng);
      if (auto d = decode<msg::PolicyWeightsPubSubType, msg::PolicyWeights>(junk.data)) {
        if (!validate(*d, 13, 3)) continue;  // decodes into valid weights: not garbage to a validator
        ++wgarbage_counted;
      }
      ASSERT_EQ(garbage_weights.write(junk), WriteResult::kOk);
      ASSERT_TRUE(garbage_weights.wait_for_acks(10s));
      ++wgarbage;
      std::this_thread::sleep_for(20ms);  // keep-last 1: let the actor take each one
    }
    rejected_weights += wgarbage;  // decodable ones fail validation, the others fail to decode: all counted
    EXPECT_TRUE(wait_actor([&](const auto& s) { return s.weights_rejected() == rejected_weights && s.env_steps() > steps0; }, 10s))
        << "weights_rejected " << as.weights_rejected() << ", expected " << rejected_weights;
    EXPECT_EQ(as.policy_version(), 5u);
    EXPECT_EQ(as.weights_received(), 1u);
    // Still flying policy 5 and publishing: steps and stored transitions keep growing.
    ASSERT_TRUE(wait_actor([&](const auto& s) { return s.env_steps() > steps0 + 1000; }, 20s));
    EXPECT_EQ(as.policy_version(), 5u);
    EXPECT_TRUE(wait_stats([&](const auto& s) { return s.inserted() > inserted0 + 1000; }, 20s));
    EXPECT_EQ(rs.rejected(), expect_rejected) << "the replay rejected some of the actor's own transitions";
    std::printf("part 2: %zu bad weights + %llu garbage weights (%llu decodable) sent; actor weights_rejected %llu, "
                "policy version %llu, env steps %llu -> %llu, replay inserted %llu -> %llu\n",
                bad_weights().size(), static_cast<unsigned long long>(wgarbage),
                static_cast<unsigned long long>(wgarbage_counted), static_cast<unsigned long long>(as.weights_rejected()),
                static_cast<unsigned long long>(as.policy_version()), static_cast<unsigned long long>(steps0),
                static_cast<unsigned long long>(as.env_steps()), static_cast<unsigned long long>(inserted0),
                static_cast<unsigned long long>(rs.inserted()));

    // A good policy after all that is applied.
    ASSERT_EQ(weights.write(good_weights(9)), WriteResult::kOk);
    EXPECT_TRUE(wait_actor([](const auto& s) { return s.policy_version() == 9; }, 10s))
        << "the actor did not apply good weights after the garbage: version " << as.policy_version();
    EXPECT_EQ(as.weights_received(), 2u);
    const std::string alog = read_file(actor.log);
    const int wwarn = count_lines(alog, "rejected weights");
    std::printf("actor log: %d 'rejected weights' warnings for %llu rejections\n", wwarn,
                static_cast<unsigned long long>(rejected_weights));
    EXPECT_GE(wwarn, 1);
    EXPECT_LT(static_cast<std::uint64_t>(wwarn), rejected_weights);
    add_shm_files(replay.pid, child_shm);
    add_shm_files(actor.pid, child_shm);
    add_shm_files(::getpid(), own.files);
  }

  stop(actor, "skyforge_actor");
  stop(replay, "skyforge_replay");
  const std::string rlog = read_file(replay.log), alog = read_file(actor.log);
  EXPECT_NE(rlog.find("replay server stopping"), std::string::npos) << rlog;
  EXPECT_NE(alog.find("actor 0 stopping"), std::string::npos) << alog;
  // A clean stop leaves none of the children's shared-memory files (any left are removed by sweep).
  EXPECT_FALSE(child_shm.empty());
  for (const auto& f : child_shm) {
    std::error_code ec;
    EXPECT_FALSE(std::filesystem::exists(f, ec)) << "left behind: " << f;
  }
  if (!::testing::Test::HasFailure()) std::filesystem::remove_all(tmp);
  else std::printf("logs kept in %s\n", tmp.c_str());
}

}  // namespace
}  // namespace skyforge::dds
