// The update schedule: how many learner updates the collected experience pays for. One class
// for both the single-process trainer (which runs the updates in line) and the replay server
// of the distributed system (which serves the learner exactly that many mini-batches), so the
// two train with the same data-to-update ratio.
//   PER_EPISODE (paper): each ended episode adds epochs x clamp(size / batch, 1, max_minibatches);
//   PER_STEP: updates_per_step per environment step (fractions carried over).
// Updates owed while the replay holds fewer than min_size transitions are dropped (the learner
// cannot sample yet). Pure.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>

#include "skyforge/config/checkpoint.pb.h"
#include "skyforge/config/config.pb.h"

namespace skyforge::replay {

class UpdateSchedule {
 public:
  UpdateSchedule(const config::Schedule& cfg, std::size_t batch_size, std::size_t min_size);

  // Experience of `steps` environment steps, `episodes` of them episode ends, after which the
  // replay holds `replay_size` transitions. Returns the updates it adds.
  // `max_updates` caps what this call adds (the replay's per-batch bound; the surplus is dropped).
  std::uint64_t on_experience(std::size_t steps, std::size_t episodes, std::size_t replay_size,
                              std::uint64_t max_updates = UINT64_MAX);
  // What on_experience would add (before any cap), without changing the schedule.
  std::uint64_t would_add(std::size_t steps, std::size_t episodes, std::size_t replay_size) const;
  std::uint64_t scheduled() const { return scheduled_; }

  config::ScheduleState save_state() const;
  void restore_state(const config::ScheduleState& s);

 private:
  config::Schedule cfg_;
  std::size_t batch_, min_size_;
  double pending_ = 0.0;
  std::uint64_t scheduled_ = 0;
};

}  // namespace skyforge::replay
