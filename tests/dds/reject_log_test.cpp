// RejectLog's rate limit on given times: every rejection is counted, at most one warning per
// second of the given clock is logged, the first one at once.
#include <gtest/gtest.h>

#include "skyforge/dds/process.h"

namespace skyforge::dds {
namespace {

using namespace std::chrono_literals;

TEST(RejectLog, OneWarningASecondAndEveryRejectionCounted) {
  spdlog::set_level(spdlog::level::off);
  RejectLog log("test messages");
  const RejectLog::Clock::time_point t0{};
  EXPECT_TRUE(log.reject("a", t0));       // the first one at once
  EXPECT_FALSE(log.reject("b", t0 + 10ms));
  EXPECT_FALSE(log.reject("c", t0 + 999ms));
  EXPECT_TRUE(log.reject("d", t0 + 1s));  // a second after the last warning
  for (int k = 1; k <= 250; ++k) log.reject("burst", t0 + 1s + k * 10ms);  // 2.5 s of rejections
  EXPECT_EQ(log.total(), 254u);
  EXPECT_EQ(log.warnings(), 4u);  // t0, 1 s, 2 s, 3 s
  EXPECT_TRUE(log.reject("later", t0 + 1h));
}

TEST(RejectLog, ABackwardsStepNeverSilencesForever) {
  spdlog::set_level(spdlog::level::off);
  RejectLog log("test messages");
  const RejectLog::Clock::time_point t0 = RejectLog::Clock::time_point{} + 10s;
  EXPECT_TRUE(log.reject("a", t0));
  EXPECT_FALSE(log.reject("b", t0 - 5s));  // earlier than the last warning: within the second
  EXPECT_TRUE(log.reject("c", t0 + 1s));
}

}  // namespace
}  // namespace skyforge::dds
