// Whether a peer is alive: heard within `timeout_s` of now. Each change is reported once, so
// callers log transitions and act on them (the learner on each actor's heartbeat, an actor on
// the learner's: pause or keep flying). Pure: every time is given (tests step it by hand).
#pragma once

#include <chrono>

namespace skyforge {

class Liveness {
 public:
  using time_point = std::chrono::steady_clock::time_point;
  enum class Change { kNone, kLost, kBack };

  // `start`: the time silence is counted from until the peer is first heard.
  Liveness(double timeout_s, time_point start) : timeout_s_(timeout_s), last_(start) {}

  // The peer was heard at t: kBack if it had been reported lost (silent_s() still tells for how
  // long until the next call), else kNone.
  Change heard(time_point t) {
    gap_s_ = seconds(t - last_);
    last_ = t;
    if (!lost_) return Change::kNone;
    lost_ = false;
    return Change::kBack;
  }
  // kLost once, when the silence first passes the timeout.
  Change check(time_point now) {
    if (lost_ || seconds(now - last_) <= timeout_s_) return Change::kNone;
    lost_ = true;
    return Change::kLost;
  }
  bool alive() const { return !lost_; }
  double silent_s(time_point now) const { return seconds(now - last_); }
  // The silence the last heard() ended.
  double last_gap_s() const { return gap_s_; }

 private:
  static double seconds(std::chrono::steady_clock::duration d) { return std::chrono::duration<double>(d).count(); }
  double timeout_s_;
  time_point last_;
  double gap_s_ = 0.0;
  bool lost_ = false;
};

}  // namespace skyforge
