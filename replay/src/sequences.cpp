#include "skyforge/replay/sequences.h"

namespace skyforge::replay {
namespace {

std::uint64_t holes(const ActorSequences::Position& p) {
  if (p.ahead.empty()) return 0;
  return (*p.ahead.rbegin() + 1 - p.next) - p.ahead.size();
}

}  // namespace

ActorSequences::Verdict ActorSequences::check(std::uint32_t actor, std::uint64_t instance, std::uint64_t seq) {
  const auto it = pos_.find(actor);
  if (it == pos_.end() || it->second.instance != instance) return Verdict::kNew;  // a sequence we start on
  if (seq < it->second.next || it->second.ahead.count(seq)) {
    ++duplicates_;
    return Verdict::kDuplicate;
  }
  return Verdict::kNew;
}

void ActorSequences::stored(std::uint32_t actor, std::uint64_t instance, std::uint64_t seq) {
  auto [it, fresh] = pos_.try_emplace(actor);
  Position& p = it->second;
  if (fresh || p.instance != instance) {
    if (!fresh) lost_ += holes(p);  // the old instance's holes can no longer be filled
    p = Position{instance, seq + 1, {}};
    return;
  }
  if (seq < p.next) return;
  if (seq > p.next) {
    p.ahead.insert(seq);
    if (p.ahead.size() > kMaxAhead) {  // give the holes up
      lost_ += holes(p);
      p.next = *p.ahead.rbegin() + 1;
      p.ahead.clear();
    }
    return;
  }
  ++p.next;
  while (!p.ahead.empty() && *p.ahead.begin() == p.next) {
    p.ahead.erase(p.ahead.begin());
    ++p.next;
  }
}

std::uint64_t ActorSequences::lost() const {
  std::uint64_t n = lost_;
  for (const auto& [actor, p] : pos_) n += holes(p);
  return n;
}

std::uint64_t ActorSequences::durable_next(std::uint32_t actor, std::uint64_t instance) const {
  const auto it = durable_.find(actor);
  return it != durable_.end() && it->second.instance == instance ? it->second.next : 0;
}

void ActorSequences::save(google::protobuf::RepeatedPtrField<config::ActorSequence>& out,
                          const std::map<std::uint32_t, Position>& state) const {
  // Only the contiguous part: batches held out of order are resent by their actor (seq above
  // last_seq) after a restart.
  for (const auto& [actor, p] : state) {
    if (p.next == 0) continue;
    auto* e = out.Add();
    e->set_actor_id(actor);
    e->set_instance(p.instance);
    e->set_last_seq(p.next - 1);
  }
}

void ActorSequences::restore(const google::protobuf::RepeatedPtrField<config::ActorSequence>& in) {
  pos_.clear();
  for (const auto& e : in) pos_[e.actor_id()] = Position{e.instance(), e.last_seq() + 1, {}};
  durable_ = pos_;
}

}  // namespace skyforge::replay
