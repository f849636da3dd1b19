// The replay's decision whether actors may publish, and what a returning learner owes: one
// pure class for what replay_main once spread over two threads. Inputs are the update
// schedule's totals, the learner's requests and a time the caller passes in (an injected
// clock: tests step it by hand).
//   - Actors may publish while the rate limiter's update backlog cap allows it
//     (RateLimiter::backlog_allows: within `max_backlog` updates of the schedule, 0 = no limit);
//     with KEEP_FLYING also while the learner is absent.
//   - The learner is absent when it was heard once (a sample request, or one waiting for data)
//     and not for `liveness_timeout_s`; none is expected before its first request.
//   - Updates owed for an outage are capped at `outage_cap` (4 x max_backlog in the replay) when
//     the learner is served again: it resumes the data-to-update ratio instead of replaying the
//     whole outage.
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
    std::uint64_t outage_cap = 0;  // 0 = none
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
  // ended capped (once per outage).
  std::uint64_t served_for_return(std::uint64_t scheduled, std::uint64_t served);

 private:
  Config cfg_;
  bool heard_ = false, absent_ = false, was_absent_ = false;
  time_point last_heard_{};
};

}  // namespace skyforge::replay
