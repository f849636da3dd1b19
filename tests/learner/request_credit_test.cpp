// The learner's sample-request credit on given times: up to requests_in_flight outstanding,
// forgotten while no replay is matched, all sent again after the timeout without an answer, a
// warning for silences over 10 s at most every 10 s.
#include <gtest/gtest.h>

#include "skyforge/learner/request_credit.h"

namespace skyforge::learner {
namespace {

using namespace std::chrono_literals;

TEST(RequestCredit, KeepsInFlightOutstanding) {
  const RequestCredit::time_point t0{};
  RequestCredit c(4, 10.0, t0);
  EXPECT_FALSE(c.check(true, t0).now);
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
  c.sent();
  c.sent();
  EXPECT_FALSE(c.check(false, t0 + 1s).now);
  EXPECT_EQ(c.to_send(), 2u);  // the replay went away: what was sent is lost
}

TEST(RequestCredit, ResendAfterTimeoutAndWarnRarely) {
  const RequestCredit::time_point t0{};
  RequestCredit c(2, 3.0, t0);
  c.sent();
  c.sent();
  EXPECT_FALSE(c.check(true, t0 + 3s).now);  // not yet past the timeout
  auto r = c.check(true, t0 + 3100ms);
  EXPECT_TRUE(r.now);
  EXPECT_FALSE(r.warn);  // 3.1 s of silence: debug only
  EXPECT_EQ(c.to_send(), 2u);
  c.sent();
  c.sent();
  r = c.check(true, t0 + 6200ms);
  EXPECT_TRUE(r.now);
  EXPECT_FALSE(r.warn);
  c.sent();
  r = c.check(true, t0 + 10300ms);
  EXPECT_TRUE(r.now);
  EXPECT_TRUE(r.warn);  // over 10 s of silence, no warning yet
  EXPECT_NEAR(r.silent_s, 10.3, 1e-9);
  c.sent();
  r = c.check(true, t0 + 13400ms);
  EXPECT_TRUE(r.now);
  EXPECT_FALSE(r.warn);  // warned 3 s ago
  c.sent();
  c.answered(t0 + 14s);
  EXPECT_FALSE(c.check(true, t0 + 16s).now);  // answered: the timeout counts from there
}

}  // namespace
}  // namespace skyforge::learner
