// How many environment steps one actor id has flown, as the distributed learner counts them
// (the run's total is the sum, and it ends the run at trainer.total_steps). An actor process
// restarted under the same id counts its steps from 0 again: the steps of its earlier instances
// go to `base`, so the total never goes back; late messages of a retired instance are ignored.
// The whole view goes into the learner's checkpoint, so a restarted learner continues the count
// of an actor that kept flying instead of adding its steps again. Pure.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "skyforge/config/checkpoint.pb.h"

namespace skyforge::learner {

class ActorSteps {
 public:
  std::uint64_t total() const { return base_ + steps_; }

  // The actor's report: its process instance and that instance's step count.
  void report(std::uint64_t instance, std::uint64_t steps) {
    if (instance == instance_ || instance_ == 0) {
      // Only a checkpoint of the old format leaves instance 0 with a count: a count below it
      // then means the actor restarted while the learner was away.
      if (instance_ == 0 && steps < steps_) base_ += steps_, steps_ = 0;
      instance_ = instance;
      steps_ = std::max(steps_, steps);
      return;
    }
    if (std::find(retired_.begin(), retired_.end(), instance) != retired_.end()) return;  // late message
    retired_.push_back(instance_);
    if (retired_.size() > kMaxRetired) retired_.erase(retired_.begin());
    base_ += steps_;
    instance_ = instance;
    steps_ = steps;
  }

  void save(config::ActorSequence& out) const {
    out.set_env_steps(steps_);
    out.set_instance(instance_);
    out.set_base_env_steps(base_);
    out.clear_retired_instances();
    for (std::uint64_t r : retired_) out.add_retired_instances(r);
  }
  // A checkpoint written before base_env_steps existed holds the total in env_steps and no
  // instance: restored as a count to continue (the old rule above).
  void restore(const config::ActorSequence& in) {
    steps_ = in.env_steps();
    instance_ = in.has_base_env_steps() ? in.instance() : 0;
    base_ = in.base_env_steps();
    retired_.assign(in.retired_instances().begin(), in.retired_instances().end());
  }

 private:
  static constexpr std::size_t kMaxRetired = 64;
  std::uint64_t steps_ = 0;     // of the current instance
  std::uint64_t base_ = 0;      // of earlier instances
  std::uint64_t instance_ = 0;  // 0: not heard yet
  std::vector<std::uint64_t> retired_;
};

}  // namespace skyforge::learner
