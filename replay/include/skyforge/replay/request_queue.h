// The sample requests the replay has yet to answer, oldest first, and how much of the oldest it
// may serve now. A learner re-sends requests that went unanswered (one written before the
// replay's reader matched it is lost), so only the newest `capacity` (requests_in_flight) are
// kept: repeats add no credit and the queue stays bounded. A request is served with what the
// update schedule owes, at most the mini-batches it asks for. Pure: a template over the request
// type, so the replay core stays free of the DDS messages (replay_request_queue tests it with a
// plain struct).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <deque>

namespace skyforge::replay {

template <class Request>
class RequestQueue {
 public:
  explicit RequestQueue(std::size_t capacity) : capacity_(capacity == 0 ? 1 : capacity) {}

  // Adds a request; the oldest beyond the capacity are dropped (returns how many).
  std::size_t push(const Request& r) {
    q_.push_back(r);
    std::size_t dropped = 0;
    for (; q_.size() > capacity_; ++dropped) q_.pop_front();
    return dropped;
  }
  bool empty() const { return q_.empty(); }
  std::size_t size() const { return q_.size(); }
  const Request& front() const { return q_.front(); }
  Request pop() {
    Request r = q_.front();
    q_.pop_front();
    return r;
  }
  // A request taken but not delivered goes back to the front.
  void requeue(const Request& r) { q_.push_front(r); }

  // Mini-batches to serve a request asking for `asked` now: what the schedule owes
  // (scheduled - served), at most `asked`; 0 = nothing yet.
  static std::uint32_t claim(std::uint64_t scheduled, std::uint64_t served, std::uint32_t asked) {
    const std::uint64_t owed = scheduled > served ? scheduled - served : 0;
    return static_cast<std::uint32_t>(std::min<std::uint64_t>(owed, asked));
  }

 private:
  std::size_t capacity_;
  std::deque<Request> q_;
};

}  // namespace skyforge::replay
