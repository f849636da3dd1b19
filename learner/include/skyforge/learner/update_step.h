// One learner update on a sampled mini-batch, the same in both trainers (skyforge_train's
// Trainer and skyforge_learner's LearnerNode): the mirror augmentation (augment.h), the
// normalisation with the replay's normaliser, the agent's update, and for a prioritized replay
// the batch's new priorities, |TD error| + kPriorityFloor (so that no item's priority is 0 and
// it can still be sampled). Pure: the caller samples the batch and hands the priorities on (to
// its replay buffer, or as a PriorityUpdate message).
#pragma once

#include <span>
#include <vector>

#include "skyforge/common/rng.h"
#include "skyforge/learner/augment.h"
#include "skyforge/learner/td3.h"
#include "skyforge/replay/replay.h"

namespace skyforge::learner {

inline constexpr double kPriorityFloor = 1e-6;

// Updates `agent` on `batch` (augmented and normalised in place). With `priorities` non-null
// (a prioritized replay) it holds the batch's new priorities afterwards. Returns the stats to
// report: this update's, with the actor's carried from `last` when it did not train the actor.
UpdateStats update_step(Td3& agent, replay::Batch& batch, const Mirror& mirror, Rng& rng, std::span<const double> mean,
                        std::span<const double> std, std::vector<double>* priorities, const UpdateStats& last);

}  // namespace skyforge::learner
