#include "skyforge/learner/curriculum.h"

#include <stdexcept>
#include <string>

#include "skyforge/common/checkpoint.h"

namespace skyforge::learner {

CurriculumController::CurriculumController(const config::Curriculum& cfg)
    : enabled_(cfg.enabled()),
      gate_(cfg.gate()),
      promote_evals_(cfg.promote_evals()),
      window_size_(cfg.window()),
      threshold_(cfg.promote_success_rate()),
      num_stages_(cfg.stage_size()),
      stage_(static_cast<int>(cfg.start_stage())) {
  if (num_stages_ == 0) throw std::invalid_argument("CurriculumController: no stages");
  if (stage_ >= num_stages_) throw std::invalid_argument("CurriculumController: start_stage out of range");
}

bool CurriculumController::record(int episode_stage, bool success) {
  if (episode_stage != stage_) return false;
  window_.push_back(success);
  successes_ += success;
  if (window_.size() > window_size_) {
    successes_ -= window_.front();
    window_.pop_front();
  }
  if (!enabled_ || gate_ != config::Curriculum::TRAINING_EPISODES || at_last_stage() ||
      window_.size() < window_size_ || success_rate() < threshold_)
    return false;
  ++stage_;
  window_.clear();
  successes_ = 0;
  evals_passed_ = 0;
  return true;
}

bool CurriculumController::record_evaluation(int eval_stage, double success_rate) {
  if (gate_ != config::Curriculum::EVALUATION || eval_stage != stage_) return false;
  evals_passed_ = success_rate >= threshold_ ? evals_passed_ + 1 : 0;
  if (!enabled_ || at_last_stage() || evals_passed_ < static_cast<int>(promote_evals_)) return false;
  ++stage_;
  window_.clear();
  successes_ = 0;
  evals_passed_ = 0;
  return true;
}

double CurriculumController::success_rate() const {
  return window_.empty() ? 0.0 : static_cast<double>(successes_) / static_cast<double>(window_.size());
}

void CurriculumController::restore(int stage, const std::deque<bool>& window, int evals_passed) {
  if (stage < 0 || stage >= num_stages_) throw std::invalid_argument("CurriculumController::restore: bad stage");
  if (evals_passed < 0) throw std::invalid_argument("CurriculumController::restore: negative evaluation count");
  stage_ = stage;
  evals_passed_ = evals_passed;
  window_ = window;
  successes_ = 0;
  for (bool s : window_) successes_ += s;
}

config::CurriculumState CurriculumController::save_state() const {
  config::CurriculumState s;
  s.set_stage(stage_);
  for (bool b : window_) s.add_window(b);
  s.set_evals_passed(evals_passed_);
  return s;
}

void CurriculumController::restore_state(const config::CurriculumState& s) {
  if (s.stage() < 0 || s.stage() >= num_stages_)
    throw CheckpointError("curriculum stage " + std::to_string(s.stage()) + " does not exist in this config");
  if (s.evals_passed() < 0) throw CheckpointError("curriculum state with a negative evaluation count");
  restore(s.stage(), std::deque<bool>(s.window().begin(), s.window().end()), s.evals_passed());
}

}  // namespace skyforge::learner
