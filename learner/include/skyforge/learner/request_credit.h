// How many sample requests the distributed learner keeps outstanding at the replay, and when it
// sends them again. Requests written while no replay is matched would be lost (the topic is
// volatile), so none count as outstanding then; requests not answered within `timeout_s` are
// all sent again (the replay keeps only the newest requests_in_flight, so the repeats add no
// credit). A silence of more than 10 s is worth a warning, at most one every 10 s. Pure: every
// time is given (dds_request_credit tests it by hand).
#pragma once

#include <chrono>
#include <cstdint>

namespace skyforge::learner {

class RequestCredit {
 public:
  using time_point = std::chrono::steady_clock::time_point;
  struct Resend {
    bool now = false;      // the outstanding requests timed out: they are sent again
    bool warn = false;     // log it as a warning (else at debug level)
    double silent_s = 0;   // since the last answer
  };

  RequestCredit(std::uint32_t in_flight, double timeout_s, time_point start)
      : in_flight_(in_flight), timeout_s_(timeout_s), last_sample_(start), last_answer_(start), last_warning_(start) {}

  // Before sending: `matched` is whether a replay is matched both ways. Returns whether the
  // outstanding requests timed out (they are then forgotten, to be sent again).
  Resend check(bool matched, time_point now) {
    Resend r;
    if (!matched) outstanding_ = 0;
    if (outstanding_ == 0 || seconds(now - last_sample_) <= timeout_s_) return r;
    r.now = true;
    r.silent_s = seconds(now - last_answer_);
    r.warn = r.silent_s > 10.0 && seconds(now - last_warning_) > 10.0;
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
    last_sample_ = last_answer_ = now;
  }
  std::uint32_t outstanding() const { return outstanding_; }

 private:
  static double seconds(std::chrono::steady_clock::duration d) { return std::chrono::duration<double>(d).count(); }
  std::uint32_t in_flight_;
  double timeout_s_;
  std::uint32_t outstanding_ = 0;
  time_point last_sample_, last_answer_, last_warning_;
};

}  // namespace skyforge::learner
