// Liveness on given times: lost once after the timeout of silence, back once when heard again,
// and the silence a heartbeat ended.
#include <gtest/gtest.h>

#include "skyforge/common/liveness.h"

namespace skyforge {
namespace {

using namespace std::chrono_literals;
using Change = Liveness::Change;

TEST(Liveness, LostOnceBackOnce) {
  const Liveness::time_point t0{};
  Liveness l(3.0, t0);
  EXPECT_EQ(l.check(t0 + 3s), Change::kNone);  // exactly the timeout: still alive
  EXPECT_EQ(l.heard(t0 + 2s), Change::kNone);
  EXPECT_EQ(l.check(t0 + 4s), Change::kNone);  // 2 s since heard
  EXPECT_EQ(l.check(t0 + 5100ms), Change::kLost);
  EXPECT_FALSE(l.alive());
  EXPECT_EQ(l.check(t0 + 9s), Change::kNone);  // reported once
  EXPECT_DOUBLE_EQ(l.silent_s(t0 + 9s), 7.0);
  EXPECT_EQ(l.heard(t0 + 10s), Change::kBack);
  EXPECT_DOUBLE_EQ(l.last_gap_s(), 8.0);
  EXPECT_TRUE(l.alive());
  EXPECT_EQ(l.heard(t0 + 11s), Change::kNone);
  EXPECT_EQ(l.check(t0 + 14s), Change::kNone);
  EXPECT_EQ(l.check(t0 + 14500ms), Change::kLost);
}

TEST(Liveness, NeverHeardCountsFromTheStart) {
  const Liveness::time_point t0 = Liveness::time_point{} + 100s;
  Liveness l(1.0, t0);
  EXPECT_EQ(l.check(t0 + 900ms), Change::kNone);
  EXPECT_EQ(l.check(t0 + 1100ms), Change::kLost);
}

}  // namespace
}  // namespace skyforge
