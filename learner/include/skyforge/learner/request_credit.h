// How many sample requests the distributed learner keeps outstanding at the replay, and when it
// sends them again. The request topic is volatile, so a request written before the replay's
// reader has matched the learner's writer is lost, and matching is not symmetric: the learner
// may see the replay matched a moment before the replay sees the learner. So:
//  - none count as outstanding while no replay is matched;
//  - whenever the matching changes (a replay came or went: `links` differs) the requests are
//    sent at once and then again at 0.25, 0.5, 1, 2... s (capped at `timeout_s`) until the first
//    answer, so a restarted learner or replay is served within a fraction of a second;
//  - once answers flow, requests not answered within `timeout_s` are all sent again (the replay
//    keeps only the newest requests_in_flight, so the repeats add no credit; a long wait can be
//    the replay's rate limit or warm-up, not a loss).
// A silence of more than 10 s after an answer is worth a warning, at most one every 10 s;
// waiting for the first answer (discovery, warm-up) is not. Pure: every time is given
// (dds_request_credit tests it by hand).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <limits>

namespace skyforge::learner {

class RequestCredit {
 public:
  using time_point = std::chrono::steady_clock::time_point;
  static constexpr double kFirstRetryS = 0.25;
  struct Resend {
    bool now = false;       // the outstanding requests are forgotten: send them again
    bool rematched = false; // because the matching changed
    bool warn = false;      // log it as a warning (else at debug level)
    bool answered = false;  // an answer has arrived since the last (re)match
    double silent_s = 0;    // since the last answer
  };

  RequestCredit(std::uint32_t in_flight, double timeout_s, time_point start)
      : in_flight_(in_flight), timeout_s_(timeout_s), last_sample_(start), last_answer_(start), last_warning_(start) {}

  // Before sending: `matched` is whether a replay is matched both ways, `links` anything that
  // changes when a replay comes or goes (the matched counts). Returns whether the outstanding
  // requests were forgotten (to be sent again now).
  Resend check(bool matched, std::uint64_t links, time_point now) {
    Resend r;
    r.answered = answered_;
    if (!matched) {
      outstanding_ = 0;
      return r;
    }
    if (links != links_) {
      links_ = links;
      answered_ = r.answered = false;
      retry_s_ = kFirstRetryS;
      r.now = r.rematched = outstanding_ > 0;
      outstanding_ = 0;
      last_sample_ = now;
      return r;
    }
    const double wait_s = answered_ ? timeout_s_ : retry_s_;
    if (outstanding_ == 0 || seconds(now - last_sample_) <= wait_s) return r;
    if (!answered_) retry_s_ = std::min(2 * retry_s_, timeout_s_);
    r.now = true;
    r.silent_s = seconds(now - last_answer_);
    r.warn = answered_ && r.silent_s > 10.0 && seconds(now - last_warning_) > 10.0;
    if (r.warn) last_warning_ = now;
    outstanding_ = 0;
    last_sample_ = now;
    return r;
  }
  // How many requests to write now.
  std::uint32_t to_send() const { return outstanding_ < in_flight_ ? in_flight_ - outstanding_ : 0; }
  void sent() { ++outstanding_; }
  // A sample batch arrived: it answered one request.
  void answered(time_point now) {
    if (outstanding_ > 0) --outstanding_;
    answered_ = true;
    last_sample_ = last_answer_ = now;
  }
  std::uint32_t outstanding() const { return outstanding_; }

 private:
  static double seconds(std::chrono::steady_clock::duration d) { return std::chrono::duration<double>(d).count(); }
  std::uint32_t in_flight_;
  double timeout_s_;
  std::uint32_t outstanding_ = 0;
  std::uint64_t links_ = std::numeric_limits<std::uint64_t>::max();
  bool answered_ = false;
  double retry_s_ = kFirstRetryS;
  time_point last_sample_, last_answer_, last_warning_;
};

}  // namespace skyforge::learner
