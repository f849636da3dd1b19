// The replay's queue of sample requests: the newest `capacity` kept (repeats add no credit),
// oldest served first, a request not delivered back at the front, and the claim rule.
#include <gtest/gtest.h>

#include "skyforge/replay/request_queue.h"

namespace skyforge::replay {
namespace {

struct Req {
  int id = 0;
  std::uint32_t batches = 0;
};

TEST(RequestQueue, KeepsTheNewestOldestFirst) {
  RequestQueue<Req> q(3);
  EXPECT_TRUE(q.empty());
  for (int id = 1; id <= 3; ++id) EXPECT_EQ(q.push({id, 4}), 0u);
  EXPECT_EQ(q.push({4, 4}), 1u);  // a re-sent round: the oldest goes
  EXPECT_EQ(q.push({5, 4}), 1u);
  EXPECT_EQ(q.size(), 3u);
  EXPECT_EQ(q.front().id, 3);
  const Req r = q.pop();
  EXPECT_EQ(r.id, 3);
  q.requeue(r);  // not delivered: served first again
  EXPECT_EQ(q.pop().id, 3);
  EXPECT_EQ(q.pop().id, 4);
  EXPECT_EQ(q.pop().id, 5);
  EXPECT_TRUE(q.empty());
  RequestQueue<Req> zero(0);  // at least one request is kept
  zero.push({7, 1});
  EXPECT_EQ(zero.size(), 1u);
}

TEST(RequestQueue, ClaimIsWhatIsOwedAtMostWhatIsAsked) {
  EXPECT_EQ(RequestQueue<Req>::claim(100, 100, 8), 0u);  // nothing owed
  EXPECT_EQ(RequestQueue<Req>::claim(100, 120, 8), 0u);  // served ahead (restored counts)
  EXPECT_EQ(RequestQueue<Req>::claim(103, 100, 8), 3u);
  EXPECT_EQ(RequestQueue<Req>::claim(1u << 30, 0, 8), 8u);
}

}  // namespace
}  // namespace skyforge::replay
