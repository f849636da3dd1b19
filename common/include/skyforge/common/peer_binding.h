// Which participant a process takes commands from. In plain mode any participant on the domain
// can write on any topic; an actor or the replay must nevertheless obey only the learner of its
// run. PeerBinding decides that, trust-on-first-use: the first participant whose valid message
// arrives on the guarded topics (weights and stage for an actor; sample requests and priority
// updates for the replay) is bound. Messages from any other participant are refused and counted
// while the bound one is still present (the caller reports whether any writer of it is still
// matched); once it is gone (it left, or its DDS lease ran out after a kill), the next
// participant to send a valid message is bound instead: a restarted learner is taken over
// without configuration. What this cannot do: tell a rogue that speaks first (or during a
// learner's restart) from the learner. Secure mode (DDS Security access control) closes that;
// docs/DEPLOY.md says what plain mode allows.
//
// Pure: no DDS, no clock. A PeerId is a DDS GUID prefix (the participant part of a writer GUID).
#pragma once

#include <array>
#include <cstdint>
#include <set>
#include <string>

namespace skyforge {

using PeerId = std::array<std::uint8_t, 12>;

// "01.0f.aa..." (hex, dot-separated), for logs.
std::string to_string(const PeerId& id);

class PeerBinding {
 public:
  enum class Verdict {
    kAccept,   // from the bound peer
    kBound,    // first peer: now bound
    kRebound,  // the bound peer was gone: this one is bound instead
    kForeign,  // another peer while the bound one is present: refuse
  };

  // A valid message from `from`; `bound_present`: whether the bound peer still has a writer
  // matched on the guarded topics (ignored while nothing is bound).
  Verdict admit(const PeerId& from, bool bound_present);

  bool bound() const { return bound_; }
  const PeerId& peer() const { return peer_; }
  // Distinct participants refused (at most kMaxRemembered are told apart), and messages refused.
  std::uint32_t foreign_writers() const { return static_cast<std::uint32_t>(foreign_.size()); }
  std::uint64_t foreign_messages() const { return foreign_messages_; }
  std::uint32_t rebinds() const { return rebinds_; }

  static constexpr std::size_t kMaxRemembered = 1024;

 private:
  bool bound_ = false;
  PeerId peer_{};
  std::set<PeerId> foreign_;
  std::uint64_t foreign_messages_ = 0;
  std::uint32_t rebinds_ = 0;
};

}  // namespace skyforge
