// PeerBinding: trust on first use, refusal of other participants while the bound one is
// present, takeover once it is gone, and the counts the stats topics report.
#include "skyforge/common/peer_binding.h"

#include <gtest/gtest.h>

namespace skyforge {
namespace {

PeerId peer(std::uint8_t b) {
  PeerId p{};
  p.fill(b);
  return p;
}

TEST(PeerBinding, FirstValidSenderIsBoundAndOthersAreRefusedWhileItIsPresent) {
  PeerBinding b;
  EXPECT_FALSE(b.bound());
  EXPECT_EQ(b.admit(peer(1), false), PeerBinding::Verdict::kBound);
  EXPECT_TRUE(b.bound());
  EXPECT_EQ(b.peer(), peer(1));
  EXPECT_EQ(b.admit(peer(1), true), PeerBinding::Verdict::kAccept);
  EXPECT_EQ(b.admit(peer(2), true), PeerBinding::Verdict::kForeign);
  EXPECT_EQ(b.admit(peer(2), true), PeerBinding::Verdict::kForeign);
  EXPECT_EQ(b.admit(peer(3), true), PeerBinding::Verdict::kForeign);
  EXPECT_EQ(b.peer(), peer(1));
  EXPECT_EQ(b.foreign_writers(), 2u);
  EXPECT_EQ(b.foreign_messages(), 3u);
  EXPECT_EQ(b.admit(peer(1), true), PeerBinding::Verdict::kAccept);  // the bound one still is
}

TEST(PeerBinding, ANewPeerTakesOverOnlyOnceTheBoundOneIsGone) {
  PeerBinding b;
  b.admit(peer(1), false);
  EXPECT_EQ(b.admit(peer(2), true), PeerBinding::Verdict::kForeign);  // restarted learner, old lease alive
  EXPECT_EQ(b.admit(peer(2), false), PeerBinding::Verdict::kRebound);  // old one gone
  EXPECT_EQ(b.peer(), peer(2));
  EXPECT_EQ(b.rebinds(), 1u);
  EXPECT_EQ(b.foreign_writers(), 0u);  // the refused one is the peer now
  EXPECT_EQ(b.foreign_messages(), 1u);
  EXPECT_EQ(b.admit(peer(1), true), PeerBinding::Verdict::kForeign);  // the old one, if it came back
  // Messages from the bound peer are accepted whether or not the caller saw its writers.
  EXPECT_EQ(b.admit(peer(2), false), PeerBinding::Verdict::kAccept);
}

TEST(PeerBinding, RemembersABoundedNumberOfDistinctForeignPeers) {
  PeerBinding b;
  b.admit(peer(0), false);
  for (int i = 0; i < 3000; ++i) {
    PeerId p{};
    p[0] = static_cast<std::uint8_t>(i & 0xff);
    p[1] = static_cast<std::uint8_t>(i >> 8);
    p[11] = 1;
    EXPECT_EQ(b.admit(p, true), PeerBinding::Verdict::kForeign);
  }
  EXPECT_EQ(b.foreign_writers(), PeerBinding::kMaxRemembered);
  EXPECT_EQ(b.foreign_messages(), 3000u);
}

TEST(PeerBinding, PrintsAsDottedHex) {
  PeerId p{};
  p[0] = 0x01;
  p[1] = 0x0f;
  p[11] = 0xab;
  EXPECT_EQ(to_string(p), "01.0f.00.00.00.00.00.00.00.00.00.ab");
}

}  // namespace
}  // namespace skyforge
