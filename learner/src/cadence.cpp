#include "skyforge/learner/cadence.h"

#include <algorithm>
#include <cmath>

namespace skyforge::learner {

Cadence::Cadence(const config::Trainer& tc, std::uint64_t env_steps0, std::uint64_t updates0, double wall0)
    : total_steps_(tc.total_steps()),
      metrics_every_(tc.metrics_interval_steps()),
      eval_every_(tc.eval_interval_steps()),
      ckpt_every_(tc.checkpoint_interval_steps()),
      snapshot_every_s_(tc.snapshot_interval_s()),
      progress_every_s_(tc.progress_interval_s()),
      max_wall_s_(tc.max_wall_time_s()),
      next_metrics_(next_multiple(env_steps0, metrics_every_)),
      next_eval_(next_multiple(env_steps0, eval_every_)),
      next_ckpt_(next_multiple(env_steps0, ckpt_every_)),
      next_snapshot_(next_multiple(wall0, snapshot_every_s_)),
      next_progress_(wall0 + progress_every_s_),
      steps_at_line_(env_steps0),
      updates_at_line_(updates0),
      steps0_(env_steps0),
      wall_at_line_(wall0),
      wall0_(wall0) {}

// The first multiple of `interval` above `value`; 0 (never) for interval 0.
std::uint64_t Cadence::next_multiple(std::uint64_t value, std::uint64_t interval) {
  return interval == 0 ? 0 : (value / interval + 1) * interval;
}
double Cadence::next_multiple(double value, double interval) {
  return interval <= 0 ? 0 : (std::floor(value / interval) + 1) * interval;
}

Cadence::Due Cadence::poll(std::uint64_t env_steps, double wall_s) {
  Due d;
  auto step_task = [&](std::uint64_t every, std::uint64_t& next) {
    if (every == 0 || env_steps < next) return false;
    next = next_multiple(env_steps, every);
    return true;
  };
  d.metrics = step_task(metrics_every_, next_metrics_);
  d.eval = step_task(eval_every_, next_eval_);
  d.checkpoint = step_task(ckpt_every_, next_ckpt_);
  if (snapshot_every_s_ > 0 && wall_s >= next_snapshot_) {
    d.snapshot = true;
    next_snapshot_ = next_multiple(wall_s, snapshot_every_s_);
  }
  if (wall_s >= next_progress_) {
    d.progress = true;
    next_progress_ = wall_s + progress_every_s_;
  }
  return d;
}

Cadence::Progress Cadence::progress(std::uint64_t env_steps, std::uint64_t updates, double wall_s) {
  Progress p;
  const double since = std::max(1e-9, wall_s - wall_at_line_);
  p.steps_per_s = static_cast<double>(env_steps - std::min(env_steps, steps_at_line_)) / since;
  p.updates_per_s = static_cast<double>(updates - std::min(updates, updates_at_line_)) / since;
  p.percent = 100.0 * static_cast<double>(std::min(env_steps, total_steps_)) / static_cast<double>(total_steps_);
  // The mean rate of this run so far (a resumed run: since it resumed) over what is left.
  const double rate = static_cast<double>(env_steps - std::min(env_steps, steps0_)) / std::max(1e-9, wall_s - wall0_);
  const double left = static_cast<double>(total_steps_ - std::min(total_steps_, env_steps));
  p.eta_s = left / std::max(1.0, rate);
  if (out_of_time(wall_s + p.eta_s)) p.eta_s = std::max(0.0, max_wall_s_ - wall_s);  // the time limit comes first
  steps_at_line_ = env_steps;
  updates_at_line_ = updates;
  wall_at_line_ = wall_s;
  return p;
}

std::string Cadence::snapshot_tag(double wall_s) {
  std::string tag = "w";  // (not "w" + to_string(...): GCC 12 reports a false -Wrestrict on it)
  tag += std::to_string(std::llround(wall_s * 1000));
  return tag;
}

}  // namespace skyforge::learner
