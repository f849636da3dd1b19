#include "learner_node.h"

#include <google/protobuf/text_format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "skyforge/actor/policy.h"
#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"
#include "skyforge/common/process_time.h"
#include "skyforge/actor/wire.h"
#include "skyforge/replay/wire.h"
#include "skyforge/dds/validate.h"
#include "skyforge/learner/update_step.h"
#include "skyforge/learner/evaluation.h"
#include "skyforge/learner/trainer.h"

namespace skyforge::learner_node {
namespace {

namespace sl = skyforge::learner;
using ms = std::chrono::milliseconds;

std::string run_dir_of(const config::Experiment& cfg, const std::string& given) {
  if (!given.empty()) return given;
  return cfg.trainer().run_dir().empty() ? "runs/" + cfg.name() : cfg.trainer().run_dir();
}

}  // namespace

LearnerNode::LearnerNode(const config::Experiment& cfg, const dds::ProcessOptions& po, const Options& opt)
    : cfg_(cfg),
      dc_(cfg.distributed()),
      tc_(cfg.trainer()),
      run_dir_(run_dir_of(cfg, opt.run_dir)),
      model_(cfg),
      obs_dim_(model_.obs_dim()),
      act_dim_(sim::kActionDim),
      agent_(cfg.agent(), obs_dim_, act_dim_, derive_seed(cfg.seed(), 200)),
      curriculum_(cfg.curriculum()),
      norm_mean_(model_.norm_mean().begin(), model_.norm_mean().end()),
      norm_std_(model_.norm_std().begin(), model_.norm_std().end()),
      prioritized_(cfg.replay().prioritized()),
      batch_size_(cfg.agent().batch_size()),
      resumed_(load_resume(opt.resume_path)),
      rec_(resumed_ ? sl::RunRecorder(run_dir_, cfg, {ckpt_.env_steps()}) : sl::RunRecorder(run_dir_, cfg)),
      instance_(process_instance_id()),
      participant_(po.domain_options("skyforge_learner")),
      weights_writer_(participant_),
      stage_writer_(participant_),
      stats_writer_(participant_),
      request_writer_(participant_),
      priority_writer_(participant_),
      eval_writer_([this]() -> std::unique_ptr<dds::TopicWriter<msg::Evaluation>> {
        try {
          return std::make_unique<dds::TopicWriter<msg::Evaluation>>(participant_);
        } catch (const dds::DdsError& e) {
          spdlog::warn("learner: evaluations are not published ({}); in secure mode, rerun deploy/security.sh", e.what());
          return nullptr;
        }
      }()),
      samples_(participant_),
      episodes_reader_(participant_),
      actor_stats_(participant_),
      num_stages_(static_cast<std::uint32_t>(cfg.curriculum().stage_size())),
      env_steps_(ckpt_.env_steps()),
      episodes_(ckpt_.episodes()),
      wall_offset_(ckpt_.wall_s()),
      cpu0_(process_cpu_seconds()),
      mirror_(cfg.agent().mirror_augmentation() ? sl::Mirror(model_) : sl::Mirror()),
      mirror_rng_(derive_seed(cfg.seed(), 410)),
      cadence_(tc_, ckpt_.env_steps(), static_cast<std::uint64_t>(agent_.updates()), ckpt_.wall_s()) {
  spdlog::info("learner on domain {}: {} {}-{}, batch {}, weights every {} updates, stage {}, run dir {}", po.domain,
               agent_.is_td3() ? "TD3" : "DDPG", cfg.agent().actor_hidden(0),
               cfg.agent().actor_hidden(cfg.agent().actor_hidden_size() - 1), batch_size_, dc_.weights_every_updates(),
               cfg.curriculum().stage(curriculum_.stage()).name(), run_dir_);
  spdlog::info("progress lines: env steps done/total (%), ep episodes, ret/succ/err over the recent training "
               "episodes, stage, upd updates (per s), env steps/s, q mean critic value, actors heard, lag policy "
               "versions between the acting and the learning policy (mean), wall time, ETA");
  for (const auto& a : ckpt_.actors()) actors_[a.actor_id()].steps.restore(a);
  if (resumed_)
    spdlog::info("resumed from {}: {} updates, policy version {}, {} env steps, stage {}", resume_file_,
                 agent_.updates(), agent_.actor_updates(), env_steps_, cfg.curriculum().stage(curriculum_.stage()).name());
  weights_at_ = static_cast<std::uint64_t>(agent_.updates());
  updates_at_stats_ = static_cast<std::uint64_t>(agent_.updates());
  pu_.schema_version(msg::TYPES_VERSION);
}

// --resume: agent, curriculum, counters and the last normaliser from the checkpoint.
bool LearnerNode::load_resume(const std::string& path) {
  if (path.empty()) return false;
  resume_file_ = read_resume_checkpoint(path, "learner_", "learner", ckpt_);
  config::Experiment saved;
  if (!google::protobuf::TextFormat::ParseFromString(ckpt_.config(), &saved))
    throw CheckpointError(resume_file_ + ": its config does not parse");
  check_resume_config(saved, cfg_);
  try {
    agent_.restore_state(ckpt_.agent());
    curriculum_.restore_state(ckpt_.curriculum());
  } catch (const CheckpointError& e) {
    throw CheckpointError(resume_file_ + ": " + e.what());
  }
  // The last normaliser the replay sent (none in a checkpoint written before the first sample
  // batch: then the environment's, as at a fresh start). Any other size is corrupt.
  if (ckpt_.norm_mean_size() != 0 || ckpt_.norm_std_size() != 0) {
    if (ckpt_.norm_mean_size() != obs_dim_ || ckpt_.norm_std_size() != obs_dim_)
      throw CheckpointError(resume_file_ + ": normaliser of " + std::to_string(ckpt_.norm_mean_size()) + "/" +
                            std::to_string(ckpt_.norm_std_size()) + " values, expected " + std::to_string(obs_dim_));
    for (int i = 0; i < obs_dim_; ++i)
      if (!std::isfinite(ckpt_.norm_mean(i)) || !(ckpt_.norm_std(i) > 0) || !std::isfinite(ckpt_.norm_std(i)))
        throw CheckpointError(resume_file_ + ": normaliser entry " + std::to_string(i) +
                              " is not finite with a positive std");
    norm_mean_.assign(ckpt_.norm_mean().begin(), ckpt_.norm_mean().end());
    norm_std_.assign(ckpt_.norm_std().begin(), ckpt_.norm_std().end());
  }
  return true;
}

double LearnerNode::wall() const { return wall_offset_ + seconds_since(t0_); }

// ---- publishing ----

void LearnerNode::publish_weights() {
  auto w = actor::to_weights(agent_.actor(), norm_mean_, norm_std_, static_cast<std::uint64_t>(agent_.actor_updates()),
                           env_steps_);
  w.instance(instance_);
  // (Keep-last 1: a write does not wait for readers. A failure is reported once; the next
  // publication, a few updates later, carries newer weights anyway.)
  if (weights_writer_.write(w) != dds::WriteResult::kOk && failed_weights_writes_++ == 0)
    spdlog::warn("learner: weights could not be written (version {}); actors fly the previous ones until the next",
                 w.version());
}

void LearnerNode::publish_stage() {
  msg::CurriculumStage s;
  s.schema_version(msg::TYPES_VERSION);
  s.stage(static_cast<std::uint32_t>(curriculum_.stage()));
  s.name(cfg_.curriculum().stage(curriculum_.stage()).name());
  s.learner_updates(static_cast<std::uint64_t>(agent_.updates()));
  // A lost stage would leave the actors in the old one until the next promotion: retried.
  dds::WriteResult r = dds::WriteResult::kError;
  for (int attempt = 0; attempt < 5 && (r = stage_writer_.write(s)) != dds::WriteResult::kOk; ++attempt) {
  }
  if (r != dds::WriteResult::kOk)
    spdlog::error("learner: curriculum stage {} could not be published after 5 attempts", s.stage());
}

void LearnerNode::publish_evaluation(const sl::InRunEvaluation& e) {
  if (!eval_writer_) return;
  const auto& r = e.result;
  msg::Evaluation m;
  m.schema_version(msg::TYPES_VERSION);
  m.env_steps(env_steps_);
  m.updates(static_cast<std::uint64_t>(agent_.updates()));
  m.stage(static_cast<std::uint32_t>(e.stage));
  m.stage_name(cfg_.curriculum().stage(e.stage).name());
  m.trials(static_cast<std::uint32_t>(r.trials));
  m.success_rate(r.success_rate);
  m.mean_return(r.mean_return);
  m.mean_error(r.mean_error);
  m.precision(r.precision);
  m.crossing_error(r.crossing_error);
  m.peak_tilt_deg(r.peak_tilt_deg);
  m.peak_speed_mps(r.peak_speed_mps);
  m.saturated_fraction(r.saturated_fraction);
  m.crashes(static_cast<std::uint32_t>(r.crashes));
  m.mean_waypoint_time_s(r.mean_waypoint_time);
  m.wall_s(wall());
  // Every k-th point, so at most kMaxEvaluationPoints, and the last one (where it ended).
  const auto& pts = e.first_trial;
  const std::size_t k = std::max<std::size_t>(1, (pts.size() + dds::kMaxEvaluationPoints - 1) / dds::kMaxEvaluationPoints);
  // A print's points are the nozzle tip and its reference, with where the bead was laid.
  const bool print = !pts.empty() && pts.front().print;
  std::vector<float> flat;
  std::vector<std::uint8_t> bead;
  std::uint32_t n = 0;
  for (std::size_t i = 0; i < pts.size() && n < dds::kMaxEvaluationPoints; i += k, ++n) {
    const auto& p = i + k >= pts.size() ? pts.back() : pts[i];
    const sim::Vec3& a = print ? p.tip : p.position;
    const sim::Vec3& b = print ? p.reference : p.target;
    for (double v : {p.t, a.x(), a.y(), a.z(), b.x(), b.y(), b.z()}) flat.push_back(static_cast<float>(v));
    if (print) bead.push_back(p.extruding ? (p.laying ? 2 : 1) : 0);
  }
  m.trajectory_points(n);
  m.trajectory(std::move(flat));
  m.print(print);
  m.bead(std::move(bead));
  if (eval_writer_->write(m) != dds::WriteResult::kOk) spdlog::warn("learner: the evaluation could not be published");
}

std::uint64_t LearnerNode::total_env_steps() const {
  std::uint64_t s = 0;
  for (const auto& [id, a] : actors_) s += a.total();
  return s;
}

void LearnerNode::policy_lag(double& mean, double& max) const {
  mean = max = 0;
  int k = 0;
  for (const auto& [id, a] : actors_) {
    if (!a.has_stats) continue;
    const double lag = a.lag_at_report;
    mean += lag;
    max = std::max(max, lag);
    ++k;
  }
  if (k > 0) mean /= k;
}

void LearnerNode::publish_stats(clock_type::time_point now) {
  const double dt = std::max(1e-6, std::chrono::duration<double>(now - last_stats_).count());
  msg::LearnerStats s;
  s.schema_version(msg::TYPES_VERSION);
  s.updates(static_cast<std::uint64_t>(agent_.updates()));
  s.updates_per_second(static_cast<double>(static_cast<std::uint64_t>(agent_.updates()) - updates_at_stats_) / dt);
  s.critic_loss(last_update_.critic_loss);
  s.actor_loss(last_update_.actor_loss);
  s.mean_q(last_update_.mean_q);
  s.policy_version(static_cast<std::uint64_t>(agent_.actor_updates()));
  double lag_mean = 0, lag_max = 0;
  policy_lag(lag_mean, lag_max);
  s.mean_policy_lag(lag_mean);
  s.max_policy_lag(lag_max);
  s.stage(static_cast<std::uint32_t>(curriculum_.stage()));
  s.env_steps(env_steps_);
  s.episodes(episodes_);
  s.recent_return(recent_.mean_return());
  s.recent_success(recent_.success_rate());
  s.recent_error(recent_.mean_error());
  s.samples_per_second(static_cast<double>(samples_received_ - samples_at_stats_) / dt);
  s.wait_fraction((wait_s_ - wait_at_stats_) / dt);
  s.uptime_s(std::chrono::duration<double>(now - t0_).count());
  std::uint32_t alive = 0, silent = 0;
  for (const auto& [id, a] : actors_) {
    if (!a.has_stats) continue;
    (a.live && !a.live->alive() ? silent : alive) += 1;
  }
  s.actors_alive(alive);
  s.actors_silent(silent);
  stats_writer_.write(s);
  last_stats_ = now;
  updates_at_stats_ = static_cast<std::uint64_t>(agent_.updates());
  samples_at_stats_ = samples_received_;
  wait_at_stats_ = wait_s_;
}

// ---- the run directory ----

config::PolicySnapshot LearnerNode::snapshot() const {
  auto s = sl::policy_snapshot(cfg_, agent_, norm_mean_, norm_std_, env_steps_, curriculum_.stage());
  s.set_wall_s(wall());
  s.set_cpu_s(process_cpu_seconds() - cpu0_);  // this process only: actors and replay are apart
  return s;
}

// The learner's state (--resume): written with every policy checkpoint and every
// distributed.learner_checkpoint_period_s, the newest trainer.keep_checkpoints kept.
void LearnerNode::save_state() {
  config::LearnerCheckpoint c;
  c.set_config(to_text(cfg_));
  *c.mutable_agent() = agent_.save_state();
  *c.mutable_curriculum() = curriculum_.save_state();
  c.set_updates(static_cast<std::uint64_t>(agent_.updates()));
  c.set_env_steps(env_steps_);
  c.set_episodes(episodes_);
  c.set_weights_version(static_cast<std::uint64_t>(agent_.actor_updates()));
  c.mutable_norm_mean()->Add(norm_mean_.begin(), norm_mean_.end());
  c.mutable_norm_std()->Add(norm_std_.begin(), norm_std_.end());
  c.set_wall_s(wall());
  for (const auto& [id, a] : actors_) {
    auto* e = c.add_actors();
    e->set_actor_id(id);
    a.steps.save(*e);
  }
  rec_.state_checkpoint(c, "learner", "learner_", static_cast<std::uint64_t>(agent_.updates()), tc_.keep_checkpoints());
  last_state_ = clock_type::now();
}

void LearnerNode::run_eval() {
  // The final evaluation right after the cadence's at the same step would repeat it (eval.csv
  // would get the same row twice): one evaluation per env-step count, as in skyforge_train.
  if (env_steps_ == last_eval_step_) return;
  last_eval_step_ = env_steps_;
  const actor::Policy policy(agent_.actor(), norm_mean_, norm_std_);
  const int current = curriculum_.stage();
  const auto& e = last_eval_ = sl::evaluate_in_run(cfg_, policy, current);
  rec_.eval(env_steps_, e.result, wall());
  sl::log_in_run_evaluation(cfg_, e, env_steps_);
  publish_evaluation(e);
  stop_success_ = stop_success_ || e.stop;
  if (curriculum_.record_evaluation(current, e.gate.success_rate)) {
    spdlog::info("curriculum: promoted from {} to {} after {} passing evaluations",
                 cfg_.curriculum().stage(current).name(), cfg_.curriculum().stage(curriculum_.stage()).name(),
                 cfg_.curriculum().promote_evals());
    publish_stage();
  }
}

// ---- from the actors ----

// Episodes -> curriculum, run directory, env step count.
void LearnerNode::take_episodes() {
  msg::EpisodeBatch eb;
  bad_episodes_.count_undecodable(episodes_reader_);
  while (episodes_reader_.take(eb, ms(0))) {
    if (auto why = dds::validate(eb, num_stages_)) {
      bad_episodes_.reject(*why);
      continue;
    }
    actors_[eb.actor_id()].report(eb.instance(), eb.env_steps());
    // The run's env steps, as in skyforge_train's episodes.csv (and what --resume trims by).
    const std::uint64_t run_steps = total_env_steps();
    for (std::size_t i = 0; i < eb.count(); ++i) {
      sim::EpisodeSummary e;
      e.stage = static_cast<int>(eb.stage()[i]);
      e.end = static_cast<sim::EpisodeEnd>(eb.end()[i]);
      e.episode_return = eb.episode_return()[i];
      e.steps = static_cast<int>(eb.steps()[i]);
      e.waypoints_reached = eb.waypoints_reached()[i];
      e.final_distance = eb.final_distance()[i];
      e.settled_error = e.final_distance;  // the wire carries the final distance only
      ++episodes_;
      rec_.episode(run_steps, e, static_cast<int>(eb.actor_id()));
      recent_.add(e);
      if (curriculum_.record(e.stage, e.end == sim::EpisodeEnd::kSuccess)) {
        spdlog::info("curriculum: promoted to {} after {} episodes", cfg_.curriculum().stage(curriculum_.stage()).name(),
                     episodes_);
        publish_stage();
      }
    }
  }
}

void LearnerNode::take_actor_stats() {
  msg::ActorStats as;
  bad_stats_.count_undecodable(actor_stats_);
  while (actor_stats_.take(as, ms(0))) {
    if (as.schema_version() != msg::TYPES_VERSION) {
      bad_stats_.reject("schema_version " + std::to_string(as.schema_version()));
      continue;
    }
    auto& a = actors_[as.actor_id()];
    a.report(as.instance(), as.env_steps());
    a.policy_version = as.policy_version();
    // Compared on arrival: against the learner's version at print time instead, a 1 Hz report
    // would read as a whole stats period of updates behind (about 1000 at 2k actor updates/s).
    a.lag_at_report = static_cast<double>(agent_.actor_updates()) - static_cast<double>(a.policy_version);
    a.has_stats = true;
    const auto heard = clock_type::now();
    if (!a.live) a.live.emplace(dc_.liveness_timeout_s(), heard);
    if (a.live->heard(heard) == Liveness::Change::kBack)
      spdlog::info("liveness: actor {} back after {:.1f} s of silence", as.actor_id(), a.live->last_gap_s());
  }
}

// An actor whose heartbeat stopped is reported once, within the timeout.
void LearnerNode::check_liveness() {
  const auto now = clock_type::now();
  for (auto& [id, a] : actors_) {
    if (a.live && a.live->check(now) == Liveness::Change::kLost)
      spdlog::warn("liveness: actor {} silent for {:.1f} s (last policy version {})", id, a.live->silent_s(now),
                   a.policy_version);
  }
}

// ---- from the replay ----

// Keeps requests outstanding (learner::RequestCredit): none while no replay is matched, sent at
// once and then with a short backoff whenever a replay comes or goes until it answers, and
// again after distributed.request_timeout_s without an answer once answers flow.
void LearnerNode::request_samples() {
  const int writers = samples_.matched(), readers = request_writer_.matched();
  const bool matched = readers > 0 && writers > 0;
  const std::uint64_t links = (static_cast<std::uint64_t>(readers) << 32) | static_cast<std::uint32_t>(writers);
  if (const auto r = credit_.check(matched, links, clock_type::now()); r.rematched)
    spdlog::debug("learner: the replay matching changed ({} reader(s), {} writer(s)): requests sent again", readers,
                  writers);
  else if (r.now && r.warn)
    spdlog::warn("no samples from the replay for {:.0f} s: re-sending requests", r.silent_s);
  else if (r.now)
    spdlog::debug("no samples from the replay for {:.1f} s{}: re-sending requests", r.silent_s,
                  r.answered ? "" : " (waiting for its first answer)");
  for (std::uint32_t k = credit_.to_send(); matched && k > 0; --k) {
    msg::SampleRequest r;
    r.schema_version(msg::TYPES_VERSION);
    r.request_id(next_request_id_++);
    r.batch_size(batch_size_);
    r.num_batches(dc_.batches_per_request());
    r.learner_version(static_cast<std::uint64_t>(agent_.actor_updates()));
    r.learner_updates(static_cast<std::uint64_t>(agent_.updates()));
    if (request_writer_.write(r) != dds::WriteResult::kOk) break;
    credit_.sent();
  }
}

void LearnerNode::train_on(const msg::SampleBatch& sb) {
  norm_mean_.assign(sb.norm_mean().begin(), sb.norm_mean().end());
  norm_std_.assign(sb.norm_std().begin(), sb.norm_std().end());
  replay_size_ = sb.replay_size();
  for (std::size_t k = 0; k < sb.num_batches() && !stop_requested(); ++k) {
    replay::extract_minibatch(sb, k, batch_);
    last_update_ = sl::update_step(agent_, batch_, mirror_, mirror_rng_, norm_mean_, norm_std_,
                                   prioritized_ ? &td_error_ : nullptr, last_update_);
    if (prioritized_) {
      pu_.replay_instance(sb.replay_instance());
      pu_.index(std::vector<std::uint64_t>(batch_.index.begin(), batch_.index.end()));
      pu_.generation(std::vector<std::uint64_t>(batch_.generation.begin(), batch_.generation.end()));
      pu_.priority(td_error_);
      if (priority_writer_.write(pu_) != dds::WriteResult::kOk && failed_priority_writes_++ == 0)
        spdlog::warn("learner: a priority update could not be written (the replay keeps the old priorities)");
    }
    if (static_cast<std::uint64_t>(agent_.updates()) >= weights_at_ + dc_.weights_every_updates()) {
      weights_at_ = static_cast<std::uint64_t>(agent_.updates());
      publish_weights();
    }
  }
  samples_received_ += static_cast<std::uint64_t>(sb.num_batches()) * sb.batch_size();
}

void LearnerNode::take_samples() {
  msg::SampleBatch sb;
  bad_samples_.count_undecodable(samples_);
  const auto w0 = clock_type::now();
  const bool got = samples_.take(sb, ms(10));
  wait_s_ += seconds_since(w0);
  if (!got) return;
  credit_.answered(clock_type::now());
  if (auto why = dds::validate(sb, static_cast<std::uint32_t>(obs_dim_), static_cast<std::uint32_t>(act_dim_)))
    bad_samples_.reject(*why);
  else
    train_on(sb);
}

// ---- cadence ----

void LearnerNode::cadence(clock_type::time_point now) {
  if (now >= next_stats_) {
    publish_stats(now);
    next_stats_ = now + std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(dc_.stats_period_s()));
  }
  const auto due = cadence_.poll(env_steps_, wall());
  if (due.metrics) {
    rec_.metrics({env_steps_, episodes_, static_cast<std::uint64_t>(agent_.updates()), curriculum_.stage(),
                  recent_.mean_return(), recent_.success_rate(), recent_.mean_error(), last_update_, replay_size_,
                  wall()});
  }
  if (due.eval) run_eval();
  if (due.checkpoint) {
    rec_.checkpoint(snapshot(), std::to_string(env_steps_));
    save_state();
  }
  if (due.snapshot) rec_.checkpoint(snapshot(), sl::Cadence::snapshot_tag(wall()));  // learning curves
  if (dc_.learner_checkpoint_period_s() > 0 && seconds_since(last_state_) >= dc_.learner_checkpoint_period_s())
    save_state();
  if (due.progress) print_progress();
}

// Before the first update the progress line says what the run waits for: the replay and the
// actors to be discovered, then the warm-up transitions (replay.min_size_to_sample).
std::string LearnerNode::startup_phase() const {
  if (request_writer_.matched() == 0 || samples_.matched() == 0) return "waiting for the replay (discovery)";
  if (actors_.empty()) return fmt::format("waiting for the actors (discovery, {} expected)", dc_.num_actors());
  return fmt::format("warm-up: {} of {} transitions before the first update, {} of {} actors flying",
                     sl::format_count(static_cast<double>(env_steps_)),
                     sl::format_count(static_cast<double>(cfg_.replay().min_size_to_sample())), actors_.size(),
                     dc_.num_actors());
}

void LearnerNode::print_progress() {
  if (agent_.updates() == 0) {
    spdlog::info("start-up: {} | {}", startup_phase(), sl::format_duration(wall()));
    return;
  }
  const double t = wall();
  const auto p = cadence_.progress(env_steps_, static_cast<std::uint64_t>(agent_.updates()), t);
  double lag_mean = 0, lag_max = 0;
  policy_lag(lag_mean, lag_max);
  // lag: how many policy versions behind the learner the actors' transitions were (mean).
  spdlog::info("step {}/{} ({:.0f}%) ep {} ret {:.1f} succ {:.0f}% err {:.3f} m stage {} | upd {} ({:.0f}/s) "
               "{} steps/s q {:.2f} | actors {} lag {:.0f} | {} ETA {}",
               sl::format_count(static_cast<double>(env_steps_)), sl::format_count(static_cast<double>(tc_.total_steps())),
               p.percent, episodes_, recent_.mean_return(), 100 * recent_.success_rate(), recent_.mean_error(),
               curriculum_.stage() + 1,
               sl::format_count(static_cast<double>(agent_.updates())), p.updates_per_s, sl::format_count(p.steps_per_s),
               last_update_.mean_q, actors_.size(), lag_mean, sl::format_duration(t), sl::format_duration(p.eta_s));
}

int LearnerNode::run() {
  publish_stage();
  publish_weights();
  while (!stop_requested() && !stop_success_ && !cadence_.steps_done(env_steps_)) {
    if (cadence_.out_of_time(wall())) {
      spdlog::warn("max_wall_time_s reached");
      break;
    }
    take_episodes();
    take_actor_stats();
    check_liveness();
    env_steps_ = total_env_steps();
    request_samples();
    take_samples();
    cadence(clock_type::now());
  }
  const bool interrupted = stop_requested();
  if (interrupted) spdlog::warn("interrupted: writing the final checkpoint");
  publish_weights();
  run_eval();
  const std::string final_path = rec_.checkpoint(snapshot(), "final");
  save_state();
  publish_stats(clock_type::now());
  rec_.close();  // a CSV row that did not reach the disk is an error (exit 1), not a silent loss
  spdlog::info("done: {} env steps, {} episodes, {} updates in {}; policy {}; run dir {}; peak RSS {:.1f} MiB",
               env_steps_, episodes_, agent_.updates(), sl::format_duration(wall()), final_path, run_dir_,
               peak_rss_mib());
  // Through the log, so that it lands in logs/learner.log, which the launcher shows.
  spdlog::info("summary\n{}", sl::final_summary(cfg_, last_eval_, final_path));
  return interrupted ? 130 : 0;
}

}  // namespace skyforge::learner_node
