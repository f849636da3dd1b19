#include "skyforge/learner/augment.h"

namespace skyforge::learner {

Mirror::Mirror(const sim::EnvModel& model) {
  const std::vector<int> layout = model.observation_layout();
  for (int i = 0; i < static_cast<int>(layout.size()); ++i) {
    switch (layout[static_cast<std::size_t>(i)]) {
      case sim::kObsAx: case sim::kObsDx: case sim::kObsVx: case sim::kObsPitch: case sim::kObsLastPitch:
      case sim::kObsLast2Pitch: case sim::kObsLast3Pitch: case sim::kObsFineDx: case sim::kObsDistX:
      case sim::kObsRefVx: case sim::kObsAhead1X: case sim::kObsAhead2X:
        x_obs_.push_back(i);
        break;
      case sim::kObsAy: case sim::kObsDy: case sim::kObsVy: case sim::kObsRoll: case sim::kObsLastRoll:
      case sim::kObsLast2Roll: case sim::kObsLast3Roll: case sim::kObsFineDy: case sim::kObsDistY:
      case sim::kObsRefVy: case sim::kObsAhead1Y: case sim::kObsAhead2Y:
        y_obs_.push_back(i);
        break;
      case sim::kObsYaw:
        x_obs_.push_back(i);
        y_obs_.push_back(i);
        break;
      default:
        break;
    }
  }
}

namespace {

void negate(float* v, const std::vector<int>& idx) {
  for (int i : idx) v[i] = -v[i];
}

}  // namespace

void Mirror::reflect(std::span<float> obs, std::span<float> action, bool in_x, bool in_y) const {
  if (in_x) {
    negate(obs.data(), x_obs_);
    action[1] = -action[1];  // pitch
  }
  if (in_y) {
    negate(obs.data(), y_obs_);
    action[0] = -action[0];  // roll
  }
}

void Mirror::apply(replay::Batch& b, Rng& rng) const {
  if (!enabled()) return;
  const auto od = static_cast<std::size_t>(b.obs_dim), ad = static_cast<std::size_t>(b.action_dim);
  for (std::size_t k = 0; k < b.size; ++k) {
    const std::uint64_t bits = rng.uniform_index(4);
    const bool in_x = bits & 1, in_y = bits & 2;
    if (!in_x && !in_y) continue;
    reflect(std::span<float>(b.obs.data() + k * od, od), std::span<float>(b.action.data() + k * ad, ad), in_x, in_y);
    if (in_x) negate(b.next_obs.data() + k * od, x_obs_);
    if (in_y) negate(b.next_obs.data() + k * od, y_obs_);
  }
}

}  // namespace skyforge::learner
