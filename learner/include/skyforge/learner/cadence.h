// The training cadence both trainers share (skyforge_train in one process, skyforge_learner in
// the distributed system): what is due at a given env-step count and run wall time. Step tasks
// (metrics, evaluation, policy checkpoints) fire on the grid of multiples of their interval, so
// a resumed run keeps its grid and a jump over several multiples fires once; policy snapshots
// for learning curves fire on multiples of trainer.snapshot_interval_s of run wall time; the
// progress line every trainer.progress_interval_s. The run ends at trainer.total_steps or
// trainer.max_wall_time_s. Pure: the caller gives the steps and the time.
#pragma once

#include <cstdint>
#include <string>

#include "skyforge/config/config.pb.h"

namespace skyforge::learner {

class Cadence {
 public:
  struct Due {
    bool metrics = false, eval = false, checkpoint = false, snapshot = false, progress = false;
  };
  // Rates since the previous progress line, share of the run done and the time left.
  struct Progress {
    double steps_per_s = 0, updates_per_s = 0, percent = 0, eta_s = 0;
  };

  // env_steps0, updates0, wall0: where the run starts (0, or a resumed run's counters).
  Cadence(const config::Trainer& tc, std::uint64_t env_steps0, std::uint64_t updates0, double wall0);

  // What is due now; each task returned is rescheduled to its next grid point.
  Due poll(std::uint64_t env_steps, double wall_s);
  // The numbers of the progress line poll() just made due (call once per progress line).
  Progress progress(std::uint64_t env_steps, std::uint64_t updates, double wall_s);

  bool steps_done(std::uint64_t env_steps) const { return env_steps >= total_steps_; }
  bool out_of_time(double wall_s) const { return max_wall_s_ > 0 && wall_s >= max_wall_s_; }
  // The tag of a wall-time snapshot: "w" and the milliseconds (policy_w<ms>.pb).
  static std::string snapshot_tag(double wall_s);

 private:
  static std::uint64_t next_multiple(std::uint64_t value, std::uint64_t interval);
  static double next_multiple(double value, double interval);

  std::uint64_t total_steps_, metrics_every_, eval_every_, ckpt_every_;
  double snapshot_every_s_, progress_every_s_, max_wall_s_;
  std::uint64_t next_metrics_, next_eval_, next_ckpt_;
  double next_snapshot_, next_progress_;
  // At the previous progress line, and at the start (for the ETA).
  std::uint64_t steps_at_line_, updates_at_line_, steps0_;
  double wall_at_line_, wall0_;
};

}  // namespace skyforge::learner
