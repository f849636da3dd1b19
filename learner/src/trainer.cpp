#include "skyforge/learner/trainer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "skyforge/actor/snapshot.h"
#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"
#include "skyforge/learner/update_step.h"

namespace skyforge::learner {
namespace {

constexpr std::chrono::milliseconds kNoWait{0};

}  // namespace

Trainer::Trainer(const config::Experiment& cfg)
    : cfg_(cfg),
      rollout_(cfg, cfg.trainer().num_envs(), derive_seed(cfg.seed(), 100)),
      agent_(std::make_unique<Td3>(cfg.agent(), rollout_.env().obs_dim(), sim::kActionDim, derive_seed(cfg.seed(), 200))),
      replay_(replay::replay_config(cfg.replay(), rollout_.env().obs_dim(), sim::kActionDim)),
      schedule_(cfg.schedule(), cfg.agent().batch_size(), cfg.replay().min_size_to_sample()),
      curriculum_(cfg.curriculum()),
      static_mean_(rollout_.env().model().norm_mean().begin(), rollout_.env().model().norm_mean().end()),
      static_std_(rollout_.env().model().norm_std().begin(), rollout_.env().model().norm_std().end()),
      explore_rng_(derive_seed(cfg.seed(), 300)),
      sample_rng_(derive_seed(cfg.seed(), 400)) {
  normalizer_ = nn::RunningNormalizer(static_mean_, static_std_, cfg.normalization().prior_count());
  if (cfg.agent().mirror_augmentation()) mirror_ = Mirror(rollout_.env().model());
  policy_ = actor::Policy(agent_->actor(), norm_mean(), norm_std());
  counters_.stage = curriculum_.stage();
}

std::vector<double> Trainer::norm_mean() const {
  if (cfg_.normalization().mode() == config::Normalization::STATIC) return static_mean_;
  return {normalizer_.mean().begin(), normalizer_.mean().end()};
}

std::vector<double> Trainer::norm_std() const {
  if (cfg_.normalization().mode() == config::Normalization::STATIC) return static_std_;
  return normalizer_.stddev();
}

void Trainer::sync_policy() { policy_.set(agent_->actor().params(), norm_mean(), norm_std()); }

void Trainer::iterate() {
  const std::size_t n = rollout_.size();
  // Transitions (n-step when agent.n_step > 1) go to the replay at once. With a samples-per-
  // insert limit the replay refuses inserts while the learner lags; in one process the learner
  // catches up right here (one update at a time) instead of blocking.
  auto& rows = rollout_.rows();
  rows.clear();
  rollout_.step(counters_.env_steps < cfg_.schedule().warmup_steps() ? nullptr : &policy_, explore_rng_);
  replay::Status st = replay::Status::kOk;
  if (rows.count > 0) {
    st = replay_.insert(rows.count, rows.obs, rows.action, rows.reward, rows.next_obs, rows.done, kNoWait);
    for (int tries = 0; st == replay::Status::kTimeout && tries < 100000; ++tries) {
      if (run_updates(1) == 0) break;
      st = replay_.insert(rows.count, rows.obs, rows.action, rows.reward, rows.next_obs, rows.done, kNoWait);
    }
  }
  if (st != replay::Status::kOk)
    throw std::logic_error("Trainer: replay refused the insert and the learner cannot sample: replay.error_buffer "
                           "is too small for this batch size and number of environments");
  if (cfg_.normalization().mode() == config::Normalization::RUNNING &&
      !normalizer_.frozen(cfg_.normalization().freeze_after()))
    normalizer_.update(rollout_.acted_on(), n);
  counters_.env_steps += n;

  const auto& ended = rollout_.last_step().finished;
  for (const sim::EpisodeSummary& e : ended) {
    ++counters_.episodes;
    if (curriculum_.record(e.stage, e.end == sim::EpisodeEnd::kSuccess)) {
      ++counters_.promotions;
      rollout_.env().set_stage(curriculum_.stage());
      counters_.stage = curriculum_.stage();
    }
  }
  const std::uint64_t updates_now = schedule_.on_experience(n, ended.size(), replay_.size());
  if (updates_now > 0) run_updates(updates_now);

  if (!ended.empty()) update_recent_means();  // the window only changes when an episode ends
  counters_.replay_size = replay_.size();
}

void Trainer::update_recent_means() {
  const auto& recent = rollout_.recent();
  if (recent.empty()) return;
  counters_.recent_return = recent.mean_return();
  counters_.recent_success = recent.success_rate();
  counters_.recent_error = recent.mean_error();
}

std::uint64_t Trainer::run_updates(std::uint64_t n) {
  const bool prioritized = cfg_.replay().prioritized();
  const auto mean = norm_mean();
  const auto std = norm_std();
  std::uint64_t done = 0;
  for (; done < n; ++done) {
    if (replay_.sample(cfg_.agent().batch_size(), sample_rng_, batch_, kNoWait) != replay::Status::kOk) break;
    counters_.last_update = update_step(*agent_, batch_, mirror_, sample_rng_, mean, std,
                                        prioritized ? &td_error_ : nullptr, counters_.last_update);
    if (prioritized) replay_.update_priorities(batch_.index, td_error_);
    ++counters_.updates;
  }
  if (done > 0) sync_policy();
  return done;
}

std::vector<sim::EpisodeSummary> Trainer::take_finished() {
  std::vector<sim::EpisodeSummary> out;
  out.swap(rollout_.finished());
  return out;
}

actor::Policy Trainer::current_policy() const { return actor::Policy(agent_->actor(), norm_mean(), norm_std()); }

EvalSummary Trainer::evaluate(int stage, int episodes, std::uint64_t seed) {
  return evaluate_stage(cfg_, current_policy(), stage, episodes, seed);
}

bool Trainer::record_evaluation(const EvalSummary& r) {
  if (!curriculum_.record_evaluation(r.stage, r.success_rate)) return false;
  ++counters_.promotions;
  rollout_.env().set_stage(curriculum_.stage());
  counters_.stage = curriculum_.stage();
  return true;
}

config::PolicySnapshot policy_snapshot(const config::Experiment& cfg, const Td3& agent, std::span<const double> mean,
                                       std::span<const double> std, std::uint64_t env_steps, int stage) {
  config::PolicySnapshot s = actor::make_snapshot(agent.actor(), mean, std);
  s.set_algorithm(agent.is_td3() ? "TD3" : "DDPG");
  s.set_version(static_cast<std::uint64_t>(agent.actor_updates()));
  s.set_env_steps(env_steps);
  s.set_stage(stage);
  actor::set_env_fields(cfg, s);
  s.set_experiment(cfg.name());
  return s;
}

config::PolicySnapshot Trainer::snapshot() const {
  return policy_snapshot(cfg_, *agent_, norm_mean(), norm_std(), counters_.env_steps, counters_.stage);
}

namespace {

config::EpisodeRecord save_episode(const sim::EpisodeSummary& e) {
  config::EpisodeRecord r;
  r.set_env(e.env);
  r.set_stage(e.stage);
  r.set_episode_return(e.episode_return);
  r.set_steps(e.steps);
  r.set_end(static_cast<int>(e.end));
  r.set_waypoints_reached(e.waypoints_reached);
  r.set_waypoints(e.waypoints);
  r.set_final_distance(e.final_distance);
  r.set_settled_error(e.settled_error);
  r.set_mass_start(e.mass_start);
  r.set_mass_end(e.mass_end);
  return r;
}

sim::EpisodeSummary load_episode(const config::EpisodeRecord& r) {
  if (r.end() < 0 || r.end() > static_cast<int>(sim::EpisodeEnd::kTimeLimit))
    throw CheckpointError("episode record with an unknown end kind " + std::to_string(r.end()));
  sim::EpisodeSummary e;
  e.env = r.env();
  e.stage = r.stage();
  e.episode_return = r.episode_return();
  e.steps = r.steps();
  e.end = static_cast<sim::EpisodeEnd>(r.end());
  e.waypoints_reached = r.waypoints_reached();
  e.waypoints = r.waypoints();
  e.final_distance = r.final_distance();
  e.settled_error = r.has_settled_error() ? r.settled_error() : r.final_distance();
  e.mass_start = r.mass_start();
  e.mass_end = r.mass_end();
  return e;
}

}  // namespace

config::TrainerCheckpoint Trainer::save_checkpoint(bool with_replay) const {
  config::TrainerCheckpoint c;
  c.set_config(to_text(cfg_));
  c.set_env_steps(counters_.env_steps);
  c.set_episodes(counters_.episodes);
  c.set_updates(counters_.updates);
  c.set_stage(counters_.stage);
  c.set_promotions(counters_.promotions);
  *c.mutable_agent() = agent_->save_state();
  *c.mutable_normalizer() = save_normalizer(normalizer_);
  *c.mutable_curriculum() = curriculum_.save_state();
  *c.mutable_schedule() = schedule_.save_state();
  if (with_replay) *c.mutable_replay() = replay_.save_state();
  *c.mutable_env() = rollout_.env().save_state();
  *c.mutable_noise() = rollout_.noise().save_state();
  *c.mutable_nstep() = rollout_.nstep().save_state();
  *c.mutable_explore_rng() = save_rng(explore_rng_);
  *c.mutable_sample_rng() = save_rng(sample_rng_);
  const auto params = policy_.network().params();
  c.mutable_policy_params()->Add(params.begin(), params.end());
  c.mutable_policy_mean()->Add(policy_.mean().begin(), policy_.mean().end());
  c.mutable_policy_std()->Add(policy_.std().begin(), policy_.std().end());
  for (const auto& e : rollout_.recent().episodes()) *c.add_recent() = save_episode(e);
  auto* u = c.mutable_last_update();
  u->set_critic_loss(counters_.last_update.critic_loss);
  u->set_actor_loss(counters_.last_update.actor_loss);
  u->set_mean_q(counters_.last_update.mean_q);
  u->set_mean_target(counters_.last_update.mean_target);
  u->set_critic_grad_norm(counters_.last_update.critic_grad_norm);
  u->set_actor_grad_norm(counters_.last_update.actor_grad_norm);
  u->set_actor_updated(counters_.last_update.actor_updated);
  return c;
}

void Trainer::restore_checkpoint(const config::TrainerCheckpoint& c) {
  agent_->restore_state(c.agent());
  load_normalizer(c.normalizer(), normalizer_, "normalizer");
  curriculum_.restore_state(c.curriculum());
  schedule_.restore_state(c.schedule());
  if (c.has_replay()) replay_.restore_state(c.replay());
  rollout_.env().restore_state(c.env());
  rollout_.noise().restore_state(c.noise());
  if (c.has_nstep()) rollout_.nstep().restore_state(c.nstep());
  else if (cfg_.agent().n_step() > 1) throw CheckpointError("checkpoint without the n-step state this run needs");
  explore_rng_ = load_rng(c.explore_rng(), "explore_rng");
  sample_rng_ = load_rng(c.sample_rng(), "sample_rng");
  if (static_cast<std::size_t>(c.policy_params_size()) != policy_.network().num_params() ||
      static_cast<std::size_t>(c.policy_mean_size()) != policy_.mean().size() ||
      static_cast<std::size_t>(c.policy_std_size()) != policy_.std().size())
    throw CheckpointError("acting policy of the wrong size");
  policy_.set({c.policy_params().data(), static_cast<std::size_t>(c.policy_params_size())},
              {c.policy_mean().data(), static_cast<std::size_t>(c.policy_mean_size())},
              {c.policy_std().data(), static_cast<std::size_t>(c.policy_std_size())});
  rollout_.recent().clear();
  for (const auto& r : c.recent()) rollout_.recent().add(load_episode(r));
  rollout_.finished().clear();
  counters_.env_steps = c.env_steps();
  counters_.episodes = c.episodes();
  counters_.updates = c.updates();
  counters_.stage = c.stage();
  counters_.promotions = c.promotions();
  const auto& u = c.last_update();
  counters_.last_update = {u.critic_loss(), u.actor_loss(), u.mean_q(), u.mean_target(),
                           u.critic_grad_norm(), u.actor_grad_norm(), u.actor_updated()};
  counters_.replay_size = replay_.size();
  update_recent_means();
}

}  // namespace skyforge::learner
