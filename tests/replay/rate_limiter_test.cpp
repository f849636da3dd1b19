// Rate limiter of ReplayBuffer (Reverb SampleToInsertRatio semantics, counted in transitions):
// minimum size, samples-per-insert budget with its error buffer on both sides, blocking and
// unblocking across threads, close(), timeouts, stats counters, validation.
// Every blocking call here has a timeout, so a broken limiter fails a test instead of hanging.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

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

TEST(RateLimiter, MinSizeBlocksSamplingUntilReached) {
  ReplayBuffer rb(limiter_config(10, 0.0, 0.0));
  ASSERT_EQ(insert_n(rb, 9), Status::kOk);
  Rng rng(1);
  Batch b;
  const auto t0 = Clock::now();
  EXPECT_EQ(rb.sample(1, rng, b, 20ms), Status::kTimeout);
  const double waited = ms_since(t0);
  EXPECT_GE(waited, 19.0);
  EXPECT_LT(waited, 250.0);  // returns not much later than the timeout (generous: shared CPUs)
  EXPECT_EQ(b.size, 0u);     // nothing sampled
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
  const double waited = ms_since(t0);
  EXPECT_GE(waited, 19.0);
  EXPECT_LT(waited, 250.0);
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

  std::atomic<bool> finished{false};
  Status result = Status::kOk;
  double thread_ms = 0.0;
  std::thread learner([&] {
    Rng r(5);
    Batch b;
    const auto t0 = Clock::now();
    result = rb.sample(2, r, b, 5000ms);
    thread_ms = ms_since(t0);
    finished = true;
  });
  const bool waiting = eventually([&] { return rb.stats().sample_waits == waits_before + 1; });
  std::this_thread::sleep_for(20ms);
  EXPECT_TRUE(waiting);
  EXPECT_FALSE(finished.load()) << "the sampler should be blocked";
  ASSERT_EQ(insert_n(rb, 1), Status::kOk);  // +4 samples of budget
  learner.join();
  EXPECT_EQ(result, Status::kOk);
  EXPECT_LT(thread_ms, 4000.0);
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
    result = insert_n(rb, 1, 5000ms);
    finished = true;
  });
  const bool waiting = eventually([&] { return rb.stats().insert_waits == waits_before + 1; });
  std::this_thread::sleep_for(20ms);
  EXPECT_TRUE(waiting);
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

  Status sample_result = Status::kOk, insert_result = Status::kOk;
  double sample_ms = 0.0, insert_ms = 0.0;
  std::thread learner([&] {
    Rng r(7);
    Batch b;
    const auto t0 = Clock::now();
    sample_result = rb.sample(1, r, b, 5000ms);
    sample_ms = ms_since(t0);
  });
  std::thread actor([&] {
    const auto t0 = Clock::now();
    insert_result = insert_n(full, 1, 5000ms);
    insert_ms = ms_since(t0);
  });
  EXPECT_TRUE(eventually([&] { return rb.stats().sample_waits == 1; }));
  EXPECT_TRUE(eventually([&] { return full.stats().insert_waits == 1; }));
  rb.close();
  full.close();
  learner.join();
  actor.join();
  EXPECT_EQ(sample_result, Status::kClosed);
  EXPECT_EQ(insert_result, Status::kClosed);
  EXPECT_LT(sample_ms, 4000.0);
  EXPECT_LT(insert_ms, 4000.0);
  // Later calls return kClosed at once, and change nothing.
  Rng rng(8);
  Batch b;
  const auto t0 = Clock::now();
  EXPECT_EQ(rb.sample(1, rng, b, 1000ms), Status::kClosed);
  EXPECT_EQ(insert_n(rb, 1, 1000ms), Status::kClosed);
  EXPECT_LT(ms_since(t0), 500.0);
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
  std::this_thread::sleep_for(20ms);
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
  // Spans are checked before any waiting: an insert that would block still throws at once.
  ReplayBuffer rb(limiter_config(10, 4.0, 0.0));
  ASSERT_EQ(insert_n(rb, 10), Status::kOk);
  ASSERT_EQ(insert_n(rb, 1), Status::kTimeout);
  const std::vector<float> obs(kObs), act(kAct), one(1), two(2), three(3);
  const auto t0 = Clock::now();
  EXPECT_THROW(rb.insert(1, three, act, one, obs, one, 2000ms), std::invalid_argument);
  EXPECT_THROW(rb.insert(1, obs, two, one, obs, one, 2000ms), std::invalid_argument);
  EXPECT_THROW(rb.insert(1, obs, act, two, obs, one, 2000ms), std::invalid_argument);
  EXPECT_THROW(rb.insert(1, obs, act, one, one, one, 2000ms), std::invalid_argument);
  EXPECT_THROW(rb.insert(1, obs, act, one, obs, two, 2000ms), std::invalid_argument);
  EXPECT_THROW(rb.insert(2, obs, act, one, obs, one, 2000ms), std::invalid_argument);  // n disagrees
  EXPECT_LT(ms_since(t0), 1000.0);
  EXPECT_EQ(rb.stats().inserted, 10u);
}

}  // namespace
}  // namespace skyforge::replay
