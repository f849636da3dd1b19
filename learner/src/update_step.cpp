#include "skyforge/learner/update_step.h"

namespace skyforge::learner {

UpdateStats update_step(Td3& agent, replay::Batch& batch, const Mirror& mirror, Rng& rng, std::span<const double> mean,
                        std::span<const double> std, std::vector<double>* priorities, const UpdateStats& last) {
  mirror.apply(batch, rng);
  normalize_batch(batch, mean, std);
  const UpdateStats stats = carry_actor_stats(agent.update(batch, priorities), last);
  if (priorities)
    for (double& p : *priorities) p += kPriorityFloor;
  return stats;
}

}  // namespace skyforge::learner
