#include "skyforge/common/peer_binding.h"

#include <cstdio>

namespace skyforge {

std::string to_string(const PeerId& id) {
  std::string s;
  char buf[4];
  for (std::size_t i = 0; i < id.size(); ++i) {
    std::snprintf(buf, sizeof buf, i == 0 ? "%02x" : ".%02x", id[i]);
    s += buf;
  }
  return s;
}

PeerBinding::Verdict PeerBinding::admit(const PeerId& from, bool bound_present) {
  if (!bound_) {
    bound_ = true;
    peer_ = from;
    return Verdict::kBound;
  }
  if (from == peer_) return Verdict::kAccept;
  if (!bound_present) {
    peer_ = from;
    ++rebinds_;
    foreign_.erase(from);  // refused while the old one was there; it is the peer now
    return Verdict::kRebound;
  }
  ++foreign_messages_;
  if (foreign_.size() < kMaxRemembered) foreign_.insert(from);
  return Verdict::kForeign;
}

}  // namespace skyforge
