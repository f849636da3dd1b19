// Which transition batches of each actor the replay holds, and which of those a snapshot on
// disk covers. A batch is named (actor id, actor instance, seq): seq counts from 0 per actor
// process (instance). An actor instance's batches mostly arrive in seq order, so what the
// replay holds is every seq below `next` plus the few that came early (`ahead`: after a replay
// restart an actor's new batch can overtake its resends). From it:
//   - a resent batch it holds is a duplicate: dropped, counted;
//   - holes below the highest seq held are missing batches (lost, unless a resend fills them);
//     the holes of an instance that is replaced (the actor restarted) stay lost;
//   - another instance of the same actor id starts a new sequence.
// snapshot() takes the state a snapshot stores; mark_durable() records it once written, and
// durable_next() tells an actor which of its batches it may forget (those below). Pure.
#pragma once

#include <cstdint>
#include <map>
#include <set>

#include "skyforge/config/checkpoint.pb.h"

namespace skyforge::replay {

class ActorSequences {
 public:
  struct Position {
    std::uint64_t instance = 0;
    std::uint64_t next = 0;        // every seq below is stored
    std::set<std::uint64_t> ahead;  // stored seqs above next (out of order)
  };
  static constexpr std::size_t kMaxAhead = 4096;  // beyond: the holes are given up as lost
  enum class Verdict { kNew, kDuplicate };

  // A valid batch about to be stored: kDuplicate if it is stored already (drop it), else kNew.
  // Call stored() once it is.
  Verdict check(std::uint32_t actor, std::uint64_t instance, std::uint64_t seq);
  void stored(std::uint32_t actor, std::uint64_t instance, std::uint64_t seq);

  const std::map<std::uint32_t, Position>& positions() const { return pos_; }
  // The highest seq of `p` stored (p.next - 1 unless some came early); p.next must be > 0.
  static std::uint64_t highest(const Position& p) { return p.ahead.empty() ? p.next - 1 : *p.ahead.rbegin(); }
  std::map<std::uint32_t, Position> snapshot() const { return pos_; }
  void mark_durable(const std::map<std::uint32_t, Position>& written) { durable_ = written; }
  // First seq of `instance` of `actor` that no written snapshot covers (0: none is covered).
  std::uint64_t durable_next(std::uint32_t actor, std::uint64_t instance) const;

  std::uint64_t duplicates() const { return duplicates_; }
  // Batches missing now (holes below the highest seq held) plus those given up on.
  std::uint64_t lost() const;

  // Snapshot form (ReplaySnapshot.actors): restore() also marks the restored state durable
  // (it was read from disk).
  void save(google::protobuf::RepeatedPtrField<config::ActorSequence>& out,
            const std::map<std::uint32_t, Position>& state) const;
  void restore(const google::protobuf::RepeatedPtrField<config::ActorSequence>& in);

 private:
  std::map<std::uint32_t, Position> pos_, durable_;
  std::uint64_t duplicates_ = 0, lost_ = 0;
};

}  // namespace skyforge::replay
