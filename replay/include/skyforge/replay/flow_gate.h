// The replay's decision whether actors may publish, and what a returning learner owes: one
// pure class for what replay_main once spread over two threads. Inputs are the update
// schedule's totals, the learner's requests and a time the caller passes in (an injected
// clock: tests step it by hand).
//   - Actors may publish while the rate limiter's update backlog cap allows it
//     (RateLimiter::backlog_allows: within `max_backlog` updates of the schedule, 0 = no limit);
//     with KEEP_FLYING also while the learner is absent, as long as fewer than `outage_backlog`
//     updates are owed (0 = without limit); past that the actors pause until it is back, and
//     it is owed all of it: learning per transition is kept through the outage.
//   - The learner is absent when it was heard once (a sample request, or one waiting for data)
//     and not for `liveness_timeout_s`; none is expected before its first request.
//   - With `forgive_beyond` > 0 (the replay sets it only for an unbounded outage_backlog), the
//     updates owed for an outage beyond it are forgiven when the learner is served again: it
//     resumes the data-to-update ratio instead of replaying the whole outage, and learns less
//     per transition.
#pragma once

#include <chrono>
#include <cstdint>

#include "skyforge/replay/rate_limiter.h"

namespace skyforge::replay {

class FlowGate {
 public:
  using time_point = std::chrono::steady_clock::time_point;
  struct Config {
    RateLimiter limits;  // the rate authority; only its update backlog cap applies here
    double liveness_timeout_s = 3.0;
    bool keep_flying = true;
    std::uint64_t outage_backlog = 0;  // KEEP_FLYING flies ahead of an absent learner up to this; 0 = none
    std::uint64_t forgive_beyond = 0;  // 0 = owe everything
  };
  struct Decision {
    bool accept = false;
    std::uint64_t backlog = 0;    // scheduled - served
    bool learner_absent = false;
    bool changed = false;         // learner_absent differs from the previous decision (for the log)
  };

  explicit FlowGate(const Config& c) : cfg_(c) {}

  // A sample request arrived, or one is pending and waiting for data: the learner is there.
  void learner_heard(time_point now);
  Decision decide(std::uint64_t scheduled, std::uint64_t served, time_point now);
  // Before serving: the served count to use, with the updates owed for an outage that just
  // ended beyond forgive_beyond forgiven (once per outage).
  std::uint64_t served_for_return(std::uint64_t scheduled, std::uint64_t served);

 private:
  Config cfg_;
  bool heard_ = false, absent_ = false, was_absent_ = false;
  time_point last_heard_{};
};

// The served count after a request that says the learner has done `learner_updates` updates.
// `served` counts the updates the schedule has accounted for: the mini-batches sent plus the
// `forgiven` ones (an outage's debt beyond the cap, served_for_return). At most `in_flight`
// sent mini-batches can be on their way or waiting to be applied. A learner that resumed from
// an older checkpoint reports fewer: the mini-batches its predecessor consumed since are owed
// again (and paid within the update backlog like any other debt). Never raises the count: a
// restarted replay behind the learner serves a little more rather than starve a learner.
inline std::uint64_t served_for_learner(std::uint64_t served, std::uint64_t forgiven, std::uint64_t learner_updates,
                                        std::uint64_t in_flight) {
  const std::uint64_t sent = served > forgiven ? served - forgiven : 0;
  return sent > learner_updates + in_flight ? served - (sent - learner_updates - in_flight) : served;
}

}  // namespace skyforge::replay
