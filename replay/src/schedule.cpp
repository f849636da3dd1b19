#include "skyforge/replay/schedule.h"

#include <algorithm>
#include <cmath>

#include "skyforge/common/checkpoint.h"

namespace skyforge::replay {

UpdateSchedule::UpdateSchedule(const config::Schedule& cfg, std::size_t batch_size, std::size_t min_size)
    : cfg_(cfg), batch_(std::max<std::size_t>(batch_size, 1)), min_size_(min_size) {}

std::uint64_t UpdateSchedule::would_add(std::size_t steps, std::size_t episodes, std::size_t replay_size) const {
  if (replay_size < min_size_) return 0;
  if (cfg_.mode() == config::Schedule::PER_EPISODE) {
    const std::uint64_t per_epoch = std::clamp<std::uint64_t>(replay_size / batch_, 1, cfg_.max_minibatches());
    return static_cast<std::uint64_t>(episodes) * cfg_.epochs() * per_epoch;
  }
  return static_cast<std::uint64_t>(pending_ + cfg_.updates_per_step() * static_cast<double>(steps));
}

std::uint64_t UpdateSchedule::on_experience(std::size_t steps, std::size_t episodes, std::size_t replay_size,
                                            std::uint64_t max_updates) {
  std::uint64_t updates = 0;
  if (cfg_.mode() == config::Schedule::PER_EPISODE) {
    const std::uint64_t per_epoch = std::clamp<std::uint64_t>(replay_size / batch_, 1, cfg_.max_minibatches());
    updates = static_cast<std::uint64_t>(episodes) * cfg_.epochs() * per_epoch;
  } else {
    pending_ += cfg_.updates_per_step() * static_cast<double>(steps);
    updates = static_cast<std::uint64_t>(pending_);
    pending_ -= static_cast<double>(updates);
  }
  if (replay_size < min_size_) return 0;
  updates = std::min(updates, max_updates);
  scheduled_ += updates;
  return updates;
}

config::ScheduleState UpdateSchedule::save_state() const {
  config::ScheduleState s;
  s.set_pending(pending_);
  s.set_scheduled(scheduled_);
  return s;
}

void UpdateSchedule::restore_state(const config::ScheduleState& s) {
  if (!std::isfinite(s.pending()) || s.pending() < 0.0 || s.pending() >= 1.0)
    throw CheckpointError("schedule state: pending fraction " + std::to_string(s.pending()) + " outside [0, 1)");
  pending_ = s.pending();
  scheduled_ = s.scheduled();
}

}  // namespace skyforge::replay
