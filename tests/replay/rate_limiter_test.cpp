// The rate limiter: first its decisions as a pure value type on given counts (RateLimiter, no
// clock: minimum size, samples-per-insert budget with its error buffer on both sides, the update
// backlog cap), then ReplayBuffer built on it (Reverb SampleToInsertRatio semantics, counted in
// transitions): blocking and unblocking across threads, close(), timeouts, stats counters,
// validation. No test asserts how long anything took beyond "a timed wait never ends before its
// timeout"; a blocked caller is detected by the buffer's wait counters, not by sleeping.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

#include "skyforge/replay/rate_limiter.h"
#include "skyforge/replay/replay.h"

namespace skyforge::replay {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr int kObs = 2;
constexpr int kAct = 1;

ReplayConfig limiter_config(std::size_t min_size, double spi, double error_buffer) {
  ReplayConfig c;
  c.capacity = 1000;
  c.obs_dim = kObs;
  c.action_dim = kAct;
  c.min_size_to_sample = min_size;
  c.samples_per_insert = spi;
  c.error_buffer = error_buffer;
  return c;
}

Status insert_n(ReplayBuffer& rb, std::size_t n, std::chrono::milliseconds timeout = 0ms) {
  const std::vector<float> obs(n * kObs, 1.0f), act(n * kAct, 2.0f), rew(n, 3.0f), nxt(n * kObs, 4.0f),
      done(n, 0.0f);
  return rb.insert(n, obs, act, rew, nxt, done, timeout);
}

// Samples batches of n with a zero timeout until refused; returns how many transitions it got.
std::size_t drain(ReplayBuffer& rb, std::size_t n, Rng& rng) {
  Batch b;
  std::size_t got = 0;
  while (rb.sample(n, rng, b, 0ms) == Status::kOk) {
    got += n;
    if (got > 100000) break;  // would never end: the limiter is broken
  }
  return got;
}

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Polls until pred() holds or 2 s pass.
template <class Pred>
bool eventually(Pred pred) {
  const auto deadline = Clock::now() + 2s;
  while (!pred()) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

TEST(RateLimiterDecisions, MinimumSizeAndNoRatio) {
  const RateLimiter lim{.min_size_to_sample = 10, .samples_per_insert = 0.0, .error_buffer = 0.0};
  EXPECT_FALSE(lim.can_sample(1, 0, 0, 0));
  EXPECT_FALSE(lim.can_sample(1, 9, 9, 0));
  EXPECT_TRUE(lim.can_sample(1, 10, 10, 0));
  EXPECT_TRUE(lim.can_sample(1000000, 10, 10, 5000000));  // no ratio: sampling is never refused
  EXPECT_TRUE(lim.can_insert(1000000, 10, 10, 0));         // nor inserting
}

TEST(RateLimiterDecisions, SamplesPerInsertWithErrorBufferBothWays) {
  // spi 4, buffer 20, min size 10: centre 40; after 10 inserts (diff 40) the learner may take
  // 20 samples ahead, and the actors may insert 5 more before it samples.
  const RateLimiter lim{.min_size_to_sample = 10, .samples_per_insert = 4.0, .error_buffer = 20.0};
  EXPECT_TRUE(lim.can_sample(20, 10, 10, 0));    // diff 40 - 20 >= 40 - 20
  EXPECT_FALSE(lim.can_sample(21, 10, 10, 0));
  EXPECT_FALSE(lim.can_sample(1, 10, 10, 20));   // the budget spent
  EXPECT_TRUE(lim.can_sample(4, 11, 11, 20));    // one insert later: samples_per_insert more
  EXPECT_TRUE(lim.can_insert(5, 10, 10, 0));     // diff 40 + 20 <= 40 + 20
  EXPECT_FALSE(lim.can_insert(6, 10, 10, 0));
  EXPECT_FALSE(lim.can_insert(1, 15, 15, 0));
  EXPECT_TRUE(lim.can_insert(1, 15, 15, 4));     // 4 samples make room for one insert
  EXPECT_TRUE(lim.can_insert(1000, 9, 9, 0));    // below the minimum size inserts always are
}

TEST(RateLimiterDecisions, UpdateBacklogCap) {
  RateLimiter lim;
  EXPECT_TRUE(lim.backlog_allows(1000000, 0));  // 0: no cap
  lim.max_backlog = 100;
  EXPECT_EQ(lim.backlog(250, 100), 150u);
  EXPECT_EQ(lim.backlog(100, 250), 0u);  // served ahead (a restored count): no backlog
  EXPECT_TRUE(lim.backlog_allows(200, 100));
  EXPECT_FALSE(lim.backlog_allows(201, 100));
}

TEST(RateLimiter, MinSizeBlocksSamplingUntilReached) {
  ReplayBuffer rb(limiter_config(10, 0.0, 0.0));
  ASSERT_EQ(insert_n(rb, 9), Status::kOk);
  Rng rng(1);
  Batch b;
  const auto t0 = Clock::now();
  EXPECT_EQ(rb.sample(1, rng, b, 20ms), Status::kTimeout);
  EXPECT_GE(ms_since(t0), 19.0);  // a timed wait never ends before its timeout
  EXPECT_EQ(b.size, 0u);          // nothing sampled
  auto s = rb.stats();
  EXPECT_EQ(s.sampled, 0u);
  EXPECT_EQ(s.sample_waits, 1u);
  ASSERT_EQ(insert_n(rb, 1), Status::kOk);
  EXPECT_EQ(rb.sample(4, rng, b, 0ms), Status::kOk);
  EXPECT_EQ(b.size, 4u);
  // Without a ratio, only the minimum size applies: sampling is then never refused.
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(rb.sample(16, rng, b, 0ms), Status::kOk);
  s = rb.stats();
  EXPECT_EQ(s.sampled, 4u + 16000u);
  EXPECT_EQ(s.sample_waits, 1u);
}

TEST(RateLimiter, NoRatioMeansInsertsNeverBlock) {
  ReplayBuffer rb(limiter_config(10, 0.0, 0.0));
  for (int k = 0; k < 500; ++k) ASSERT_EQ(insert_n(rb, 7), Status::kOk);
  const auto s = rb.stats();
  EXPECT_EQ(s.inserted, 3500u);
  EXPECT_EQ(s.size, 1000u);
  EXPECT_EQ(s.insert_waits, 0u);
}

TEST(RateLimiter, SampleBudgetIsSamplesPerInsertTimesInsertsPlusBuffer) {
  constexpr double spi = 4.0, eb = 20.0;
  constexpr std::size_t min_size = 10;
  ReplayBuffer rb(limiter_config(min_size, spi, eb));
  Rng rng(2);
  ASSERT_EQ(insert_n(rb, min_size), Status::kOk);
  // After min_size inserts the learner may run error_buffer transitions ahead.
  EXPECT_EQ(drain(rb, 1, rng), 20u);
  // Then exactly samples_per_insert per further insert.
  ASSERT_EQ(insert_n(rb, 5), Status::kOk);
  EXPECT_EQ(drain(rb, 1, rng), 20u);
  ASSERT_EQ(insert_n(rb, 3), Status::kOk);
  EXPECT_EQ(drain(rb, 1, rng), 12u);
  auto s = rb.stats();
  EXPECT_EQ(s.inserted, 18u);
  EXPECT_EQ(s.sampled, 52u);  // = spi * (18 - min_size) + eb
  EXPECT_EQ(s.sample_waits, 3u);  // each drain ends with one refused (waiting) call

  // Batched samples: a batch of 8 is allowed only while the whole batch fits in the budget.
  ReplayBuffer rb2(limiter_config(min_size, spi, eb));
  ASSERT_EQ(insert_n(rb2, min_size), Status::kOk);
  EXPECT_EQ(drain(rb2, 8, rng), 16u);  // 24 > 20
  ASSERT_EQ(insert_n(rb2, 1), Status::kOk);  // budget 24: one more batch
  EXPECT_EQ(drain(rb2, 8, rng), 8u);
}

TEST(RateLimiter, InsertBlocksWhenTheLearnerLags) {
  constexpr std::size_t min_size = 10;
  ReplayBuffer rb(limiter_config(min_size, 4.0, 20.0));
  Rng rng(3);
  // Below min_size an insert is always allowed.
  for (std::size_t k = 0; k < min_size; ++k) ASSERT_EQ(insert_n(rb, 1), Status::kOk);
  // Then the actors may get error_buffer / samples_per_insert = 5 inserts ahead.
  for (int k = 0; k < 5; ++k) ASSERT_EQ(insert_n(rb, 1), Status::kOk) << k;
  const auto t0 = Clock::now();
  EXPECT_EQ(insert_n(rb, 1, 20ms), Status::kTimeout);
  EXPECT_GE(ms_since(t0), 19.0);
  auto s = rb.stats();
  EXPECT_EQ(s.inserted, 15u);  // the timed-out insert inserted nothing
  EXPECT_EQ(s.size, 15u);
  EXPECT_EQ(s.insert_waits, 1u);
  // After 4 samples there is room for exactly one more insert: a batch of 2 overshoots.
  Batch b;
  ASSERT_EQ(rb.sample(4, rng, b, 0ms), Status::kOk);
  EXPECT_EQ(insert_n(rb, 2), Status::kTimeout);
  EXPECT_EQ(insert_n(rb, 1), Status::kOk);
  EXPECT_EQ(insert_n(rb, 1), Status::kTimeout);
  s = rb.stats();
  EXPECT_EQ(s.inserted, 16u);
  EXPECT_EQ(s.insert_waits, 3u);
}

TEST(RateLimiter, InsertUnblocksAWaitingSampler) {
  ReplayBuffer rb(limiter_config(10, 4.0, 20.0));
  Rng rng(4);
  ASSERT_EQ(insert_n(rb, 10), Status::kOk);
  ASSERT_EQ(drain(rb, 1, rng), 20u);
  const auto waits_before = rb.stats().sample_waits;

  // Waits without a timeout: only the insert can release it (a broken wake-up hangs the test,
  // which ctest's timeout then fails).
  std::atomic<bool> finished{false};
  Status result = Status::kOk;
  std::thread learner([&] {
    Rng r(5);
    Batch b;
    result = rb.sample(2, r, b, std::chrono::milliseconds::max());
    finished = true;
  });
  ASSERT_TRUE(eventually([&] { return rb.stats().sample_waits == waits_before + 1; }));
  EXPECT_FALSE(finished.load()) << "the sampler should be blocked";
  ASSERT_EQ(insert_n(rb, 1), Status::kOk);  // +4 samples of budget
  learner.join();
  EXPECT_EQ(result, Status::kOk);
  EXPECT_EQ(rb.stats().sampled, 22u);
}

TEST(RateLimiter, SampleUnblocksAWaitingInserter) {
  ReplayBuffer rb(limiter_config(10, 4.0, 20.0));
  Rng rng(6);
  ASSERT_EQ(insert_n(rb, 15), Status::kOk);  // one call: size < min_size before it, so allowed
  ASSERT_EQ(insert_n(rb, 1), Status::kTimeout);
  const auto waits_before = rb.stats().insert_waits;

  std::atomic<bool> finished{false};
  Status result = Status::kOk;
  std::thread actor([&] {
    result = insert_n(rb, 1, std::chrono::milliseconds::max());
    finished = true;
  });
  ASSERT_TRUE(eventually([&] { return rb.stats().insert_waits == waits_before + 1; }));
  EXPECT_FALSE(finished.load()) << "the inserter should be blocked";
  Batch b;
  ASSERT_EQ(rb.sample(4, rng, b, 0ms), Status::kOk);
  actor.join();
  EXPECT_EQ(result, Status::kOk);
  EXPECT_EQ(rb.stats().inserted, 16u);
}

TEST(RateLimiter, CloseWakesBlockedCallersWithClosed) {
  ReplayBuffer rb(limiter_config(10, 4.0, 20.0));
  ASSERT_EQ(insert_n(rb, 5), Status::kOk);  // below min_size: samplers block
  ReplayBuffer full(limiter_config(10, 4.0, 0.0));
  ASSERT_EQ(insert_n(full, 10), Status::kOk);  // learner at 0 samples: inserters block

  // No timeouts: only close() can release them.
  Status sample_result = Status::kOk, insert_result = Status::kOk;
  std::thread learner([&] {
    Rng r(7);
    Batch b;
    sample_result = rb.sample(1, r, b, std::chrono::milliseconds::max());
  });
  std::thread actor([&] { insert_result = insert_n(full, 1, std::chrono::milliseconds::max()); });
  EXPECT_TRUE(eventually([&] { return rb.stats().sample_waits == 1; }));
  EXPECT_TRUE(eventually([&] { return full.stats().insert_waits == 1; }));
  rb.close();
  full.close();
  learner.join();
  actor.join();
  EXPECT_EQ(sample_result, Status::kClosed);
  EXPECT_EQ(insert_result, Status::kClosed);
  // Later calls return kClosed at once (without a timeout they could not return otherwise), and
  // change nothing.
  Rng rng(8);
  Batch b;
  EXPECT_EQ(rb.sample(1, rng, b, std::chrono::milliseconds::max()), Status::kClosed);
  EXPECT_EQ(insert_n(rb, 1, std::chrono::milliseconds::max()), Status::kClosed);
  const auto s = rb.stats();
  EXPECT_EQ(s.inserted, 5u);
  EXPECT_EQ(s.sampled, 0u);
  EXPECT_EQ(full.stats().inserted, 10u);
}

TEST(RateLimiter, HugeTimeoutDoesNotOverflow) {
  // milliseconds::max() as "wait forever" must still block (not time out at once from an
  // overflowed deadline) and be woken by close().
  ReplayBuffer rb(limiter_config(10, 0.0, 0.0));
  Status result = Status::kOk;
  std::thread learner([&] {
    Rng r(1);
    Batch b;
    result = rb.sample(1, r, b, std::chrono::milliseconds::max());
  });
  EXPECT_TRUE(eventually([&] { return rb.stats().sample_waits == 1; }));
  rb.close();
  learner.join();
  EXPECT_EQ(result, Status::kClosed);
}

TEST(RateLimiter, StatsCounters) {
  ReplayConfig cfg = limiter_config(4, 2.0, 4.0);
  cfg.capacity = 8;
  ReplayBuffer rb(cfg);
  Rng rng(9);
  Batch b;
  EXPECT_EQ(rb.sample(1, rng, b, 0ms), Status::kTimeout);  // wait 1 (empty)
  ASSERT_EQ(insert_n(rb, 4), Status::kOk);
  ASSERT_EQ(rb.sample(2, rng, b, 0ms), Status::kOk);
  ASSERT_EQ(rb.sample(2, rng, b, 0ms), Status::kOk);
  EXPECT_EQ(rb.sample(1, rng, b, 0ms), Status::kTimeout);  // wait 2: budget 4 spent
  ASSERT_EQ(insert_n(rb, 4), Status::kOk);                 // diff 4 + 2*4 <= centre 8 + 4
  auto s = rb.stats();
  EXPECT_EQ(s.inserted, 8u);
  EXPECT_EQ(s.sampled, 4u);
  EXPECT_EQ(s.size, 8u);
  EXPECT_EQ(s.sample_waits, 2u);
  EXPECT_EQ(s.insert_waits, 0u);
  EXPECT_EQ(insert_n(rb, 3), Status::kTimeout);  // diff 12 + 6 > centre 8 + 4
  ASSERT_EQ(insert_n(rb, 0), Status::kOk);       // empty insert: nothing to wait for
  s = rb.stats();
  EXPECT_EQ(s.inserted, 8u);
  EXPECT_EQ(s.size, 8u);
  EXPECT_EQ(s.insert_waits, 1u);
  ASSERT_EQ(rb.sample(8, rng, b, 0ms), Status::kOk);  // diff 12 - 8 >= 8 - 4
  ASSERT_EQ(insert_n(rb, 3), Status::kOk);            // diff 4 + 6 <= 12; wraps, size stays 8
  s = rb.stats();
  EXPECT_EQ(s.inserted, 11u);
  EXPECT_EQ(s.sampled, 12u);
  EXPECT_EQ(s.size, 8u);
  EXPECT_EQ(rb.size(), 8u);
}

TEST(RateLimiter, InvalidConfigAndSpansThrow) {
  EXPECT_THROW(ReplayBuffer(limiter_config(10, 4.0, -1.0)), std::invalid_argument);
  EXPECT_THROW(ReplayBuffer(limiter_config(10, std::nan(""), 1.0)), std::invalid_argument);
  EXPECT_THROW(ReplayBuffer(limiter_config(10, std::numeric_limits<double>::infinity(), 1.0)), std::invalid_argument);
  EXPECT_THROW(ReplayBuffer(limiter_config(1001, 4.0, 1.0)), std::invalid_argument);  // > capacity
  // Spans are checked before any waiting: an insert that would block forever still throws.
  ReplayBuffer rb(limiter_config(10, 4.0, 0.0));
  ASSERT_EQ(insert_n(rb, 10), Status::kOk);
  ASSERT_EQ(insert_n(rb, 1), Status::kTimeout);
  const std::vector<float> obs(kObs), act(kAct), one(1), two(2), three(3);
  constexpr auto kForever = std::chrono::milliseconds::max();
  EXPECT_THROW(rb.insert(1, three, act, one, obs, one, kForever), std::invalid_argument);
  EXPECT_THROW(rb.insert(1, obs, two, one, obs, one, kForever), std::invalid_argument);
  EXPECT_THROW(rb.insert(1, obs, act, two, obs, one, kForever), std::invalid_argument);
  EXPECT_THROW(rb.insert(1, obs, act, one, one, one, kForever), std::invalid_argument);
  EXPECT_THROW(rb.insert(1, obs, act, one, obs, two, kForever), std::invalid_argument);
  EXPECT_THROW(rb.insert(2, obs, act, one, obs, one, kForever), std::invalid_argument);  // n disagrees
  EXPECT_EQ(rb.stats().inserted, 10u);
}

}  // namespace
}  // namespace skyforge::replay
