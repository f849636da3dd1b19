#include "skyforge/sim/batch_env.h"

#include <stdexcept>

namespace skyforge::sim {

BatchEnv::BatchEnv(const config::Experiment& cfg, std::size_t n, std::uint64_t seed)
    : model_(cfg), states_(n), obs_(n * static_cast<std::size_t>(model_.obs_dim())),
      stage_(static_cast<int>(cfg.curriculum().start_stage())),
      earlier_fraction_(cfg.curriculum().earlier_stage_fraction()) {
  if (n == 0) throw std::invalid_argument("BatchEnv: need at least one environment");
  rngs_.reserve(n);
  for (std::size_t i = 0; i < n; ++i) rngs_.emplace_back(derive_seed(seed, i));
  reset_all();
}

void BatchEnv::set_stage(int stage) {
  (void)model_.stage(stage);  // range check
  stage_ = stage;
}

void BatchEnv::reset_one(std::size_t i) {
  const auto d = static_cast<std::size_t>(obs_dim());
  // Training episodes keep a share of earlier stages in the mix (never in test mode). The
  // draw happens only when there is a choice, so single-stage runs keep their streams.
  int stage = stage_;
  if (earlier_fraction_ > 0 && stage_ > 0 && !reset_opt_.test_mode && rngs_[i].uniform01() < earlier_fraction_)
    stage = static_cast<int>(rngs_[i].uniform_index(static_cast<std::uint64_t>(stage_)));
  model_.reset(stage, reset_opt_, states_[i], rngs_[i]);
  model_.observe(states_[i], rngs_[i], std::span<float>(obs_).subspan(i * d, d));
}

void BatchEnv::reset_all() {
  for (std::size_t i = 0; i < size(); ++i) reset_one(i);
}

void BatchEnv::step(std::span<const float> actions, BatchStep& out) {
  const std::size_t n = size();
  const auto d = static_cast<std::size_t>(obs_dim());
  if (actions.size() != n * kActionDim)
    throw std::invalid_argument("BatchEnv::step: expected " + std::to_string(n * kActionDim) + " actions, got " +
                                std::to_string(actions.size()));
  out.next_obs.resize(n * d);
  out.reward.resize(n);
  out.terminated.resize(n);
  out.truncated.resize(n);
  out.finished.clear();
  for (std::size_t i = 0; i < n; ++i) {
    EnvState& s = states_[i];
    const StepResult r = model_.step(actions.subspan(i * kActionDim, kActionDim), s, rngs_[i]);
    const std::span<float> next = std::span<float>(out.next_obs).subspan(i * d, d);
    model_.observe(s, rngs_[i], next);
    out.reward[i] = static_cast<float>(r.reward);
    out.terminated[i] = r.terminated;
    out.truncated[i] = r.truncated;
    if (r.done()) {
      EpisodeSummary e;
      e.env = i;
      e.stage = s.stage;
      e.episode_return = s.episode_return;
      e.steps = s.steps;
      e.end = r.end;
      e.waypoints = s.cond.waypoints.size();
      e.waypoints_reached = r.end == EpisodeEnd::kSuccess ? e.waypoints : s.waypoint_index;
      e.final_distance = r.distance;
      e.settled_error = r.end == EpisodeEnd::kSuccess ? r.settled_error : r.distance;
      e.mass_start = model_.dry_mass() + s.cond.payload;
      e.mass_end = model_.dry_mass() + s.payload;
      out.finished.push_back(e);
      reset_one(i);
    } else {
      std::copy(next.begin(), next.end(), obs_.begin() + static_cast<std::ptrdiff_t>(i * d));
    }
  }
}

}  // namespace skyforge::sim
