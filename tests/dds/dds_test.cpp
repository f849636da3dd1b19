// DDS transport on an isolated domain (derived from the process id), loopback and shared memory
// only: transition batches arrive complete and in order, weights reach a late-joining reader at
// once (transient-local), and the validator rejects every kind of malformed batch.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "skyforge/dds/dds.h"
#include "skyforge/dds/validate.h"
#include "skyforge/idl/skyforgePubSubTypes.h"
#include "batch_util.h"

namespace skyforge::dds {
namespace {

using namespace std::chrono_literals;
using TransitionWriter = Writer<msg::TransitionBatch, msg::TransitionBatchPubSubType>;
using TransitionReader = Reader<msg::TransitionBatch, msg::TransitionBatchPubSubType>;
using WeightsWriter = Writer<msg::PolicyWeights, msg::PolicyWeightsPubSubType>;
using WeightsReader = Reader<msg::PolicyWeights, msg::PolicyWeightsPubSubType>;

DomainOptions options(const char* name) {
  DomainOptions o;
  o.domain_id = 20 + static_cast<int>(::getpid() % 200);
  o.profiles_file = SKYFORGE_QOS_FILE;
  o.name = name;
  return o;
}

using testing::make_batch;

TEST(Dds, TransitionBatchesArriveCompleteAndInOrder) {
  Participant a(options("dds_test_actor")), r(options("dds_test_replay"));
  TransitionReader reader(r, kTransitionsTopic, "transitions_reader");
  TransitionWriter writer(a, kTransitionsTopic, "transitions_writer");
  ASSERT_TRUE(writer.wait_for_readers(1, 10s)) << "no match within 10 s";
  // More batches than the writer window (256), so the reliable window's back-pressure is used.
  constexpr int kBatches = 500;
  int received = 0;
  msg::TransitionBatch in;
  int timeouts = 0;
  for (int k = 0; k < kBatches; ++k) {
    // A full reliable window makes write() time out (max_blocking_time): drain and retry, as
    // every writer of this topic must.
    const auto b = make_batch(7, static_cast<std::uint64_t>(k), 64);
    WriteResult w;
    while ((w = writer.write(b)) == WriteResult::kTimeout && timeouts < 100) {
      ++timeouts;
      while (reader.take(in, 0ms)) {
        ASSERT_EQ(in.seq(), static_cast<std::uint64_t>(received));
        ++received;
      }
    }
    ASSERT_EQ(w, WriteResult::kOk);
    while (reader.take(in, 0ms)) {
      ASSERT_EQ(in.seq(), static_cast<std::uint64_t>(received));
      ++received;
    }
  }
  while (received < kBatches && reader.take(in, 2s)) {
    ASSERT_EQ(in.seq(), static_cast<std::uint64_t>(received));
    ASSERT_EQ(in.actor_id(), 7u);
    ASSERT_FALSE(validate(in, TransitionLimits{}).has_value());
    ASSERT_FLOAT_EQ(in.obs()[13 * 64 - 1], static_cast<float>(received % 1000) + 0.001f * (13 * 64 - 1));
    ++received;
  }
  EXPECT_EQ(received, kBatches);
}

TEST(Dds, LateJoiningReaderGetsTheLatestWeightsAtOnce) {
  Participant l(options("dds_test_learner")), a(options("dds_test_actor"));
  WeightsWriter writer(l, kWeightsTopic, "latched_writer");
  for (std::uint64_t v = 1; v <= 3; ++v) {
    msg::PolicyWeights w;
    w.schema_version(msg::TYPES_VERSION);
    w.version(v);
    w.params().assign(150000, 0.25f);  // ~0.6 MB, the paper actor's size
    ASSERT_EQ(writer.write(w), WriteResult::kOk);
  }
  // Created after the writes: transient-local keep-last-1 delivers version 3 only.
  WeightsReader reader(a, kWeightsTopic, "latched_reader");
  msg::PolicyWeights got;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(reader.take(got, 10s));
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(got.version(), 3u);
  EXPECT_EQ(got.params().size(), 150000u);
  EXPECT_FALSE(reader.take(got, 300ms));  // nothing older follows
  std::printf("late joiner received weights v3 (0.6 MB) %.1f ms after creating its reader\n", ms);
}

TEST(Dds, BadDomainAndProfileFileAreClearErrors) {
  DomainOptions o = options("bad");
  o.domain_id = 300;
  EXPECT_THROW(Participant p(o), DdsError);
  o = options("bad");
  o.profiles_file = "/nonexistent/qos.xml";
  EXPECT_THROW(Participant p(o), DdsError);
}

TEST(Validate, RejectsEveryKindOfMalformedBatch) {
  const TransitionLimits lim;
  EXPECT_FALSE(validate(make_batch(1, 0, 4), lim).has_value());
  auto expect_reject = [&](msg::TransitionBatch b, const std::string& why) {
    const auto r = validate(b, lim);
    ASSERT_TRUE(r.has_value()) << why;
    EXPECT_NE(r->find(why), std::string::npos) << *r;
  };
  auto b = make_batch(1, 0, 4);
  b.schema_version(99);
  expect_reject(b, "schema_version 99");
  b = make_batch(1, 0, 4);
  b.obs_dim(10);
  expect_reject(b, "dimensions");
  b = make_batch(1, 0, 4);
  b.reward().pop_back();
  expect_reject(b, "array sizes");
  b = make_batch(1, 0, 4);
  b.obs()[5] = std::numeric_limits<float>::quiet_NaN();
  expect_reject(b, "obs[5] is not finite");
  b = make_batch(1, 0, 4);
  b.next_obs()[2] = std::numeric_limits<float>::infinity();
  expect_reject(b, "next_obs[2] is not finite");
  b = make_batch(1, 0, 4);
  b.obs()[0] = 1e9f;
  expect_reject(b, "absurd");
  b = make_batch(1, 0, 4);
  b.action()[1] = 1.5f;
  expect_reject(b, "action[1]");
  b = make_batch(1, 0, 4);
  b.done()[3] = 2;
  expect_reject(b, "done[3]");
  b = make_batch(1, 0, 0);
  expect_reject(b, "empty batch");
  b = make_batch(1, 0, 4);
  b.count(1000000);
  expect_reject(b, "exceeds");
  // More ended episodes than transitions (the schedule-inflation attack): refused; as many is fine.
  b = make_batch(1, 0, 4);
  b.episodes(4);
  EXPECT_FALSE(validate(b, lim).has_value());
  b.episodes(100000);
  expect_reject(b, "episodes 100000 exceed count 4");
}

TEST(Validate, Weights) {
  msg::PolicyWeights w;
  w.schema_version(msg::TYPES_VERSION);
  w.layer_sizes({13, 8, 3});
  w.output_activation(1);
  w.params().assign(8 * 14 + 3 * 9, 0.1f);
  w.norm_mean().assign(13, 0.0);
  w.norm_std().assign(13, 1.0);
  EXPECT_FALSE(validate(w, 13, 3).has_value());
  auto bad = w;
  bad.params().pop_back();
  EXPECT_TRUE(validate(bad, 13, 3).has_value());
  bad = w;
  bad.params()[0] = std::nanf("");
  EXPECT_TRUE(validate(bad, 13, 3).has_value());
  bad = w;
  bad.norm_std()[4] = 0.0;
  EXPECT_TRUE(validate(bad, 13, 3).has_value());
  EXPECT_TRUE(validate(w, 10, 3).has_value());  // wrong architecture for this actor
}

}  // namespace
}  // namespace skyforge::dds
