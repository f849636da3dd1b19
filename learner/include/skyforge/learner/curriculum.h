// Curriculum controller (paper III-B): promotes C1 -> C2 -> ... when the current stage is
// mastered. Gate TRAINING_EPISODES (the paper): the success rate over the last `window` training
// episodes of the current stage reaches `promote_success_rate`. Gate EVALUATION: that many
// successes in `promote_evals` deterministic test-protocol evaluations of the current stage in
// a row (training episodes carry exploration noise, earlier stages and random starts, and
// their rolling rate spikes; an evaluation on trials no training episode flies does not).
// Pure.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>

#include "skyforge/config/checkpoint.pb.h"
#include "skyforge/config/config.pb.h"

namespace skyforge::learner {

class CurriculumController {
 public:
  explicit CurriculumController(const config::Curriculum& cfg);

  int stage() const { return stage_; }
  int num_stages() const { return num_stages_; }
  bool at_last_stage() const { return stage_ == num_stages_ - 1; }
  // Records a finished training episode that ran at `episode_stage` (episodes that started
  // before a promotion are ignored). Returns true when this episode triggered a promotion.
  bool record(int episode_stage, bool success);
  // Records a test-protocol evaluation of `eval_stage` with this success rate. Returns true
  // when it triggered a promotion (gate EVALUATION only; other stages' evaluations are ignored).
  bool record_evaluation(int eval_stage, double success_rate);
  bool gated_by_evaluation() const { return gate_ == config::Curriculum::EVALUATION; }
  int evaluations_passed() const { return evals_passed_; }
  double success_rate() const;
  std::size_t window_fill() const { return window_.size(); }
  const std::deque<bool>& window() const { return window_; }
  // For checkpoints.
  void restore(int stage, const std::deque<bool>& window, int evals_passed = 0);
  config::CurriculumState save_state() const;
  // CheckpointError when the stage does not exist in this config.
  void restore_state(const config::CurriculumState& s);

 private:
  bool enabled_;
  config::Curriculum::Gate gate_;
  std::uint32_t promote_evals_;
  int evals_passed_ = 0;
  std::size_t window_size_;
  double threshold_;
  int num_stages_;
  int stage_;
  std::deque<bool> window_;
  std::size_t successes_ = 0;
};

}  // namespace skyforge::learner
