// The one rate authority: how far actors (inserts) and learner (samples, updates) may run
// ahead of each other. A value type with no clock, no lock and no storage, so every decision is
// a pure function of counts the caller passes in, and each is unit-tested on given counts
// (replay_rate_limiter). The ring buffer (ReplayBuffer) asks it before every insert and sample
// in both trainers; the distributed replay also asks it whether actors may publish (the update
// backlog, FlowGate).
//   Transitions (Reverb's SampleToInsertRatio, counted in transitions): with
//     diff = samples_per_insert * inserted - sampled, centre = samples_per_insert * min_size,
//   a sample of n is allowed when size >= min_size_to_sample and
//     diff - n >= centre - error_buffer   (the learner is not ahead of the actors);
//   an insert of n is allowed when diff + samples_per_insert * n <= centre + error_buffer
//     (the actors are not ahead of the learner); an insert while size < min_size always is.
//   samples_per_insert <= 0 disables the ratio (only the minimum size applies).
//   Updates (distributed replay): actors may publish while scheduled - served <= max_backlog
//     (0 = no limit).
#pragma once

#include <cstddef>
#include <cstdint>

namespace skyforge::replay {

struct RateLimiter {
  std::size_t min_size_to_sample = 1000;
  double samples_per_insert = 0.0;
  double error_buffer = 1000.0;
  std::uint64_t max_backlog = 0;

  bool can_insert(std::size_t n, std::size_t size, std::uint64_t inserted, std::uint64_t sampled) const {
    if (samples_per_insert <= 0.0 || size < min_size_to_sample) return true;
    return diff(inserted, sampled) + samples_per_insert * static_cast<double>(n) <= centre() + error_buffer;
  }
  bool can_sample(std::size_t n, std::size_t size, std::uint64_t inserted, std::uint64_t sampled) const {
    if (size == 0 || size < min_size_to_sample) return false;
    if (samples_per_insert <= 0.0) return true;
    return diff(inserted, sampled) - static_cast<double>(n) >= centre() - error_buffer;
  }
  std::uint64_t backlog(std::uint64_t scheduled, std::uint64_t served) const {
    return scheduled > served ? scheduled - served : 0;
  }
  bool backlog_allows(std::uint64_t scheduled, std::uint64_t served) const {
    return max_backlog == 0 || backlog(scheduled, served) <= max_backlog;
  }

 private:
  double diff(std::uint64_t inserted, std::uint64_t sampled) const {
    return samples_per_insert * static_cast<double>(inserted) - static_cast<double>(sampled);
  }
  double centre() const { return samples_per_insert * static_cast<double>(min_size_to_sample); }
};

}  // namespace skyforge::replay
