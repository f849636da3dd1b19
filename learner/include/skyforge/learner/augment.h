// Mirror augmentation of sampled transitions (agent.mirror_augmentation). With yaw held at zero
// and isotropic drag, the dynamics are unchanged by reflecting the world in x (x -> -x) or in y:
// a reflection negates the x (or y) parts of accelerations, the position error and velocity, of
// a moving reference's velocity and look-ahead (the printing task, whose random toolpaths are
// as likely mirrored; its nozzle must then sit on the body's axis, as config validation checks),
// negates pitch (or roll: positive pitch tilts the thrust towards +x, positive roll towards -y)
// and yaw, and the matching tilt command. Each sampled transition is reflected in x and in y
// with probability 1/2 each, so every stored transition stands for four. Pure.
#pragma once

#include <vector>

#include "skyforge/common/rng.h"
#include "skyforge/replay/replay.h"
#include "skyforge/sim/env.h"

namespace skyforge::learner {

class Mirror {
 public:
  Mirror() = default;
  explicit Mirror(const sim::EnvModel& model);
  bool enabled() const { return !x_obs_.empty(); }
  // Reflects each transition of the raw (not yet normalised) batch in place at random.
  void apply(replay::Batch& b, Rng& rng) const;
  // Reflects one raw observation / action (tests).
  void reflect(std::span<float> obs, std::span<float> action, bool in_x, bool in_y) const;

 private:
  std::vector<int> x_obs_, y_obs_;  // observation entries negated by each reflection
};

}  // namespace skyforge::learner
