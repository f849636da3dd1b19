// An actor's side of "nothing acknowledged is lost": the transition batches it sent, kept until
// the replay reports them in a snapshot written to disk, the window of batches in flight, and
// what to resend when a new replay instance appears. Pure (no DDS, no clock): `Batch` is any
// type with seq() and count() (msg::TransitionBatch in the actor; a struct in the tests).
//   on_flow()      a flow message's entry for this actor: replay instance, highest seq held
//                  (-1: none), first seq not yet durable, whether the replay writes snapshots;
//   window_open()  fewer than `window` batches in flight to the current instance;
//   sent() / resent()  after a write; next_resend() what to write before anything new.
#pragma once

#include <algorithm>
#include <cstdint>
#include <deque>
#include <optional>

namespace skyforge::actor {

template <class Batch>
class Outbox {
 public:
  struct Flow {
    std::uint64_t replay_instance = 0;
    std::int64_t held = -1;         // highest seq of ours the replay stores
    std::uint64_t durable_next = 0;  // every seq of ours below is in a written snapshot
    bool durable = false;           // the replay writes snapshots at all
  };
  struct Restart {
    bool restarted = false;  // a new replay instance after an earlier one
    std::size_t resend = 0;  // batches queued to resend to it
    std::uint64_t lost = 0;  // without snapshots: batches in flight to the old one
  };

  Outbox(std::uint64_t retain_transitions, std::int64_t window) : limit_(retain_transitions), window_(window) {}

  Restart on_flow(const Flow& f) {
    Restart r;
    durable_ = f.durable;
    if (f.replay_instance != replay_instance_) {
      if (replay_instance_ != 0) {
        r.restarted = true;
        resend_.clear();
        for (const auto& k : retained_)
          if (k.seq() >= f.durable_next) resend_.push_back(k);
        r.resend = resend_.size();
        if (!f.durable) {
          r.lost = static_cast<std::uint64_t>(std::max<std::int64_t>(0, last_sent_ - acked_));
          lost_ += r.lost;
        }
      }
      replay_instance_ = f.replay_instance;
      acked_ = f.held;
      last_sent_ = f.held;  // nothing in flight to the new instance
    }
    acked_ = std::max(acked_, f.held);
    while (!retained_.empty() && retained_.front().seq() < f.durable_next) {  // on its disk: forget
      retained_transitions_ -= retained_.front().count();
      retained_.pop_front();
    }
    return r;
  }

  bool window_open() const { return last_sent_ - acked_ < window_; }

  std::optional<Batch> next_resend() {
    if (resend_.empty()) return std::nullopt;
    Batch b = std::move(resend_.front());
    resend_.pop_front();
    return b;
  }
  void resent(const Batch& b) {
    last_sent_ = static_cast<std::int64_t>(b.seq());
    ++resent_;
  }
  // A new batch was written; kept while the replay writes snapshots. Returns true the first time
  // the bound forces dropping one that no snapshot holds yet (for the log).
  bool sent(const Batch& b) {
    last_sent_ = static_cast<std::int64_t>(b.seq());
    if (!durable_ || limit_ == 0) return false;
    retained_.push_back(b);
    retained_transitions_ += b.count();
    bool first = false;
    while (retained_transitions_ > limit_) {
      retained_transitions_ -= retained_.front().count();
      retained_.pop_front();
      first = first || unprotected_ == 0;
      ++unprotected_;
    }
    return first;
  }

  std::int64_t last_sent() const { return last_sent_; }
  std::uint64_t resent_count() const { return resent_; }
  std::size_t retained() const { return retained_.size(); }
  std::uint64_t unprotected() const { return unprotected_; }
  std::uint64_t lost_in_flight() const { return lost_; }

 private:
  std::uint64_t limit_;
  std::int64_t window_;
  bool durable_ = false;
  std::uint64_t replay_instance_ = 0;
  std::int64_t acked_ = -1, last_sent_ = -1;
  std::deque<Batch> retained_, resend_;
  std::uint64_t retained_transitions_ = 0, resent_ = 0, unprotected_ = 0, lost_ = 0;
};

}  // namespace skyforge::actor
