// The learner's sample-request credit on given times: up to requests_in_flight outstanding,
// forgotten while no replay is matched, sent again at once and then with a short backoff when
// the matching changes until the first answer, all sent again after the timeout once answers
// flow, a warning for silences over 10 s after an answer at most every 10 s.
#include <gtest/gtest.h>

#include "skyforge/learner/request_credit.h"

namespace skyforge::learner {
namespace {

using namespace std::chrono_literals;
constexpr std::uint64_t kLinks = 0x100000001;  // one replay matched both ways

TEST(RequestCredit, KeepsInFlightOutstanding) {
  const RequestCredit::time_point t0{};
  RequestCredit c(4, 10.0, t0);
  EXPECT_FALSE(c.check(true, kLinks, t0).now);
  EXPECT_EQ(c.to_send(), 4u);
  for (int k = 0; k < 4; ++k) c.sent();
  EXPECT_EQ(c.to_send(), 0u);
  c.answered(t0 + 1s);
  EXPECT_EQ(c.to_send(), 1u);
  c.answered(t0 + 2s);
  c.answered(t0 + 2s);
  c.answered(t0 + 2s);
  c.answered(t0 + 2s);  // a repeat's answer: never below 0
  EXPECT_EQ(c.outstanding(), 0u);
}

TEST(RequestCredit, NoneOutstandingWhileUnmatched) {
  const RequestCredit::time_point t0{};
  RequestCredit c(2, 10.0, t0);
  c.check(true, kLinks, t0);
  c.sent();
  c.sent();
  EXPECT_FALSE(c.check(false, kLinks, t0 + 1s).now);
  EXPECT_EQ(c.to_send(), 2u);  // the replay went away: what was sent is lost
}

// Start-up and restarts: the first requests may reach a replay that has not matched the
// learner yet; they are repeated at 0.25, 0.5, 1, 2 ... s, capped at the timeout, until the
// first answer, with no warning (waiting for discovery or warm-up is not a fault).
TEST(RequestCredit, BacksOffFromAQuarterSecondUntilTheFirstAnswer) {
  const RequestCredit::time_point t0{};
  RequestCredit c(2, 3.0, t0);
  c.check(true, kLinks, t0);
  c.sent();
  c.sent();
  EXPECT_FALSE(c.check(true, kLinks, t0 + 200ms).now);
  auto r = c.check(true, kLinks, t0 + 300ms);
  EXPECT_TRUE(r.now);
  EXPECT_FALSE(r.rematched);
  EXPECT_EQ(c.to_send(), 2u);
  auto t = t0 + 300ms;
  for (double gap : {0.5, 1.0, 2.0, 3.0, 3.0}) {  // doubling, capped at the 3 s timeout
    c.sent();
    const auto gap_d = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(gap));
    EXPECT_FALSE(c.check(true, kLinks, t + gap_d - 10ms).now) << gap;
    r = c.check(true, kLinks, t + gap_d + 10ms);
    EXPECT_TRUE(r.now) << gap;
    EXPECT_FALSE(r.warn) << "no warning before the first answer";
    t += gap_d + 10ms;
  }
}

// A replay that comes or goes (the matched counts change, even while one stays matched: a
// restarted replay is matched before the killed one's lease ends) forgets what is outstanding
// at once and starts the backoff again.
TEST(RequestCredit, AChangedMatchingSendsAtOnce) {
  const RequestCredit::time_point t0{};
  RequestCredit c(3, 10.0, t0);
  c.check(true, kLinks, t0);
  for (int k = 0; k < 3; ++k) c.sent();
  c.answered(t0 + 1s);
  EXPECT_EQ(c.to_send(), 1u);
  c.sent();
  const auto r = c.check(true, 0x200000002, t0 + 5s);  // a second replay appeared
  EXPECT_TRUE(r.now);
  EXPECT_TRUE(r.rematched);
  EXPECT_FALSE(r.answered);
  EXPECT_EQ(c.to_send(), 3u);
  for (int k = 0; k < 3; ++k) c.sent();
  EXPECT_TRUE(c.check(true, 0x200000002, t0 + 5300ms).now);  // backoff again, not 10 s
}

TEST(RequestCredit, ResendAfterTimeoutOnceAnsweredAndWarnRarely) {
  const RequestCredit::time_point t0{};
  RequestCredit c(2, 3.0, t0);
  c.check(true, kLinks, t0);
  c.sent();
  c.answered(t0);
  c.sent();
  c.sent();
  EXPECT_FALSE(c.check(true, kLinks, t0 + 3s).now);  // not yet past the timeout
  auto r = c.check(true, kLinks, t0 + 3100ms);
  EXPECT_TRUE(r.now);
  EXPECT_TRUE(r.answered);
  EXPECT_FALSE(r.warn);  // 3.1 s of silence: debug only
  EXPECT_EQ(c.to_send(), 2u);
  c.sent();
  c.sent();
  r = c.check(true, kLinks, t0 + 6200ms);
  EXPECT_TRUE(r.now);
  EXPECT_FALSE(r.warn);
  c.sent();
  r = c.check(true, kLinks, t0 + 10300ms);
  EXPECT_TRUE(r.now);
  EXPECT_TRUE(r.warn);  // over 10 s of silence, no warning yet
  EXPECT_NEAR(r.silent_s, 10.3, 1e-9);
  c.sent();
  r = c.check(true, kLinks, t0 + 13400ms);
  EXPECT_TRUE(r.now);
  EXPECT_FALSE(r.warn);  // warned 3 s ago
  c.sent();
  c.answered(t0 + 14s);
  EXPECT_FALSE(c.check(true, kLinks, t0 + 16s).now);  // answered: the timeout counts from there
}

}  // namespace
}  // namespace skyforge::learner
