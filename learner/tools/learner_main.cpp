// skyforge_learner: the learner process of the distributed system. Trains TD3 or DDPG (the same
// Td3 core as skyforge_train) on mini-batches served by skyforge_replay, and drives the run:
//   - keeps distributed.requests_in_flight SampleRequests outstanding (credit-based flow: the
//     replay answers each with as many mini-batches as the update schedule owes);
//   - publishes the actor weights (with the replay's observation normaliser) every
//     distributed.weights_every_updates updates, transient-local so late actors get them;
//   - runs the curriculum controller on the episodes the actors report and publishes the stage;
//   - writes the run directory (RunRecorder: metrics, episodes, evaluations, checkpoints) and
//     LearnerStats; stops at trainer.total_steps environment steps over all actors.
#include <google/protobuf/text_format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>

#include "skyforge/actor/policy.h"
#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"
#include "skyforge/common/log.h"
#include "skyforge/common/process_time.h"
#include "skyforge/common/rng.h"
#include "skyforge/dds/bridge.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/process.h"
#include "skyforge/dds/topics.h"
#include "skyforge/dds/validate.h"
#include "skyforge/idl/skyforgePubSubTypes.h"
#include "skyforge/learner/augment.h"
#include "skyforge/learner/curriculum.h"
#include "skyforge/learner/evaluation.h"
#include "skyforge/learner/run_recorder.h"
#include "skyforge/learner/td3.h"
#include "skyforge/learner/trainer.h"
#include "skyforge/sim/env.h"

namespace {

namespace sd = skyforge::dds;
namespace msg = skyforge::msg;
namespace sl = skyforge::learner;
using clock_type = std::chrono::steady_clock;
using ms = std::chrono::milliseconds;

// One actor id as the learner sees it. An actor process restarted under the same id counts
// its environment steps from 0 again: its steps are added to `base`, what the id's earlier
// instances did, so the run's total never goes back. Messages of a retired instance that
// arrive late are ignored for the count.
struct ActorView {
  std::uint64_t env_steps = 0;  // of the current instance
  std::uint64_t base = 0;       // of earlier instances
  std::uint64_t instance = 0;   // 0: not heard yet (or restored from a checkpoint)
  std::vector<std::uint64_t> retired;
  std::uint64_t total() const { return base + env_steps; }
  void report(std::uint64_t inst, std::uint64_t steps) {
    if (inst == instance || instance == 0) {
      // A restored view (instance 0) continues with the same process if its count did not
      // go back; a count below it means the actor restarted while the learner was away.
      if (instance == 0 && steps < env_steps) base += env_steps, env_steps = 0;
      instance = inst;
      env_steps = std::max(env_steps, steps);
      return;
    }
    if (std::find(retired.begin(), retired.end(), inst) != retired.end()) return;  // late message
    retired.push_back(instance);
    base += env_steps;
    instance = inst;
    env_steps = steps;
  }
  std::uint64_t policy_version = 0;
  bool has_stats = false;
  clock_type::time_point last_heard{};  // latest ActorStats (the actor's heartbeat)
  bool silent = false;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skyforge_learner: the Skyforge learner process (TD3/DDPG over DDS)"};
  sd::ProcessOptions po;
  std::string run_dir, resume_path;
  sd::add_process_options(app, po);
  app.add_option("--run-dir", run_dir, "Output directory (default: trainer.run_dir or runs/<name>)");
  app.add_option("--resume", resume_path,
                 "Continue from a learner checkpoint (a learner_<updates>.ckpt file, or a run directory: its newest)");
  CLI11_PARSE(app, argc, argv);

  return sd::run_process("skyforge_learner", po, [&](const skyforge::config::Experiment& cfg) {
    const auto& dc = cfg.distributed();
    const auto& tc = cfg.trainer();
    if (run_dir.empty()) run_dir = tc.run_dir().empty() ? "runs/" + cfg.name() : tc.run_dir();

    const skyforge::sim::EnvModel model(cfg);
    const int obs_dim = model.obs_dim(), act_dim = skyforge::sim::kActionDim;
    sl::Td3 agent(cfg.agent(), obs_dim, act_dim, skyforge::derive_seed(cfg.seed(), 200));
    sl::CurriculumController curriculum(cfg.curriculum());
    std::vector<double> norm_mean(model.norm_mean().begin(), model.norm_mean().end());
    std::vector<double> norm_std(model.norm_std().begin(), model.norm_std().end());
    const bool prioritized = cfg.replay().prioritized();
    const std::uint32_t batch_size = cfg.agent().batch_size();
    // --resume: agent, curriculum, counters and the last normaliser from the checkpoint.
    skyforge::config::LearnerCheckpoint ckpt;
    std::string resume_file;
    if (!resume_path.empty()) {
      resume_file = skyforge::resolve_resume_path(resume_path, "learner_");
      skyforge::read_checkpoint(resume_file, "learner", ckpt);
      skyforge::config::Experiment saved;
      if (!google::protobuf::TextFormat::ParseFromString(ckpt.config(), &saved))
        throw skyforge::CheckpointError(resume_file + ": its config does not parse");
      skyforge::check_resume_config(saved, cfg);
      try {
        agent.restore_state(ckpt.agent());
        curriculum.restore_state(ckpt.curriculum());
      } catch (const skyforge::CheckpointError& e) {
        throw skyforge::CheckpointError(resume_file + ": " + e.what());
      }
      // The last normaliser the replay sent (none in a checkpoint written before the first
      // sample batch: then the environment's, as at a fresh start). Any other size is corrupt.
      if (ckpt.norm_mean_size() != 0 || ckpt.norm_std_size() != 0) {
        if (ckpt.norm_mean_size() != obs_dim || ckpt.norm_std_size() != obs_dim)
          throw skyforge::CheckpointError(resume_file + ": normaliser of " + std::to_string(ckpt.norm_mean_size()) +
                                          "/" + std::to_string(ckpt.norm_std_size()) + " values, expected " +
                                          std::to_string(obs_dim));
        for (int i = 0; i < obs_dim; ++i)
          if (!std::isfinite(ckpt.norm_mean(i)) || !(ckpt.norm_std(i) > 0) || !std::isfinite(ckpt.norm_std(i)))
            throw skyforge::CheckpointError(resume_file + ": normaliser entry " + std::to_string(i) + " is not finite "
                                            "with a positive std");
        norm_mean.assign(ckpt.norm_mean().begin(), ckpt.norm_mean().end());
        norm_std.assign(ckpt.norm_std().begin(), ckpt.norm_std().end());
      }
    }
    sl::RunRecorder rec = resume_file.empty() ? sl::RunRecorder(run_dir, cfg)
                                              : sl::RunRecorder(run_dir, cfg, {ckpt.env_steps()});
    const std::uint64_t instance = sd::process_instance_id();

    sd::Participant participant(po.domain_options("skyforge_learner"));
    sd::TopicWriter<msg::PolicyWeights> weights_writer(participant);
    sd::TopicWriter<msg::CurriculumStage> stage_writer(participant);
    sd::TopicWriter<msg::LearnerStats> stats_writer(participant);
    sd::TopicWriter<msg::SampleRequest> request_writer(participant);
    sd::TopicWriter<msg::PriorityUpdate> priority_writer(participant);
    sd::TopicReader<msg::SampleBatch> samples(participant);
    sd::TopicReader<msg::EpisodeBatch> episodes_reader(participant);
    sd::TopicReader<msg::ActorStats> actor_stats(participant);
    spdlog::info("learner on domain {}: {} {}-{}, batch {}, weights every {} updates, stage {}, run dir {}", po.domain,
                 agent.is_td3() ? "TD3" : "DDPG", cfg.agent().actor_hidden(0),
                 cfg.agent().actor_hidden(cfg.agent().actor_hidden_size() - 1), batch_size, dc.weights_every_updates(),
                 cfg.curriculum().stage(curriculum.stage()).name(), run_dir);

    std::uint64_t env_steps = ckpt.env_steps(), episodes = ckpt.episodes(), samples_received = 0;
    std::map<std::uint32_t, ActorView> actors;
    for (const auto& a : ckpt.actors()) actors[a.actor_id()].env_steps = a.env_steps();
    if (!resume_file.empty())
      spdlog::info("resumed from {}: {} updates, policy version {}, {} env steps, stage {}", resume_file, agent.updates(),
                   agent.actor_updates(), env_steps, cfg.curriculum().stage(curriculum.stage()).name());
    std::uint64_t failed_weights_writes = 0;
    auto publish_weights = [&] {
      auto w = sd::to_weights(agent.actor(), norm_mean, norm_std, static_cast<std::uint64_t>(agent.actor_updates()),
                                    env_steps);
      w.instance(instance);
      // (Keep-last 1: a write does not wait for readers. A failure is reported once; the next
      // publication, a few updates later, carries newer weights anyway.)
      if (weights_writer.write(w) != sd::WriteResult::kOk && failed_weights_writes++ == 0)
        spdlog::warn("learner: weights could not be written (version {}); actors fly the previous ones until the next",
                     w.version());
    };
    auto publish_stage = [&] {
      msg::CurriculumStage s;
      s.schema_version(msg::TYPES_VERSION);
      s.stage(static_cast<std::uint32_t>(curriculum.stage()));
      s.name(cfg.curriculum().stage(curriculum.stage()).name());
      s.learner_updates(static_cast<std::uint64_t>(agent.updates()));
      // A lost stage would leave the actors in the old one until the next promotion: retried.
      sd::WriteResult r = sd::WriteResult::kError;
      for (int attempt = 0; attempt < 5 && (r = stage_writer.write(s)) != sd::WriteResult::kOk; ++attempt) {
      }
      if (r != sd::WriteResult::kOk)
        spdlog::error("learner: curriculum stage {} could not be published after 5 attempts", s.stage());
    };
    publish_stage();
    publish_weights();

    const auto t0 = clock_type::now();
    const double wall_offset = ckpt.wall_s();
    auto wall = [&] { return wall_offset + sd::seconds_since(t0); };
    const double cpu0 = skyforge::process_cpu_seconds();
    auto snapshot = [&] {
      auto s = sl::policy_snapshot(cfg, agent, norm_mean, norm_std, env_steps, curriculum.stage());
      s.set_wall_s(wall());
      s.set_cpu_s(skyforge::process_cpu_seconds() - cpu0);  // this process only: actors and replay are apart
      return s;
    };
    // The learner's state (--resume): written with every policy checkpoint and every
    // distributed.learner_checkpoint_period_s, the newest trainer.keep_checkpoints kept.
    auto last_state = clock_type::now();
    auto save_state = [&] {
      skyforge::config::LearnerCheckpoint c;
      c.set_config(skyforge::to_text(cfg));
      *c.mutable_agent() = agent.save_state();
      *c.mutable_curriculum() = curriculum.save_state();
      c.set_updates(static_cast<std::uint64_t>(agent.updates()));
      c.set_env_steps(env_steps);
      c.set_episodes(episodes);
      c.set_weights_version(static_cast<std::uint64_t>(agent.actor_updates()));
      c.mutable_norm_mean()->Add(norm_mean.begin(), norm_mean.end());
      c.mutable_norm_std()->Add(norm_std.begin(), norm_std.end());
      c.set_wall_s(wall());
      for (const auto& [id, a] : actors) {
        auto* e = c.add_actors();
        e->set_actor_id(id);
        e->set_env_steps(a.total());
      }
      rec.state_checkpoint(c, "learner", "learner_", static_cast<std::uint64_t>(agent.updates()), tc.keep_checkpoints());
      last_state = clock_type::now();
    };
    std::deque<skyforge::sim::EpisodeSummary> recent;
    double recent_return = 0, recent_success = 0, recent_error = 0;
    sl::UpdateStats last_update;
    std::uint64_t replay_size = 0;
    bool stop_success = false;
    auto run_eval = [&] {
      const int stage = tc.eval_stage() >= 0 ? tc.eval_stage() : curriculum.stage();
      const skyforge::actor::Policy policy(agent.actor(), norm_mean, norm_std);
      const std::uint64_t seed = sl::in_run_eval_seed(cfg);
      const auto r = sl::evaluate_stage(cfg, policy, stage, static_cast<int>(tc.eval_episodes()), seed);
      rec.eval(env_steps, r, wall());
      spdlog::info("eval @ {} steps, {}: success {:.0f}%, settled error {:.4f} +- {:.4f} m, peak tilt {:.0f} deg, "
                   "peak speed {:.1f} m/s, return {:.1f}, crashes {}",
                   sl::format_count(static_cast<double>(env_steps)), cfg.curriculum().stage(stage).name(),
                   100 * r.success_rate, r.mean_error, r.precision, r.peak_tilt_deg, r.peak_speed_mps, r.mean_return,
                   r.crashes);
      const int last = cfg.curriculum().stage_size() - 1;
      if (tc.stop_at_success() > 0 && stage == last && curriculum.stage() == last && r.success_rate >= tc.stop_at_success())
        stop_success = true;
      const int current = curriculum.stage();
      const auto gate = stage == current ? r
                                         : sl::evaluate_stage(cfg, policy, current, static_cast<int>(tc.eval_episodes()), seed);
      if (curriculum.record_evaluation(current, gate.success_rate)) {
        spdlog::info("curriculum: promoted from {} to {} after {} passing evaluations", cfg.curriculum().stage(current).name(),
                     cfg.curriculum().stage(curriculum.stage()).name(), cfg.curriculum().promote_evals());
        publish_stage();
      }
    };

    sd::RejectLog bad_samples("sample batch"), bad_episodes("episode batch"), bad_stats("actor stats");
    const auto num_stages = static_cast<std::uint32_t>(cfg.curriculum().stage_size());
    std::uint64_t next_request_id = 0, outstanding = 0, weights_at = static_cast<std::uint64_t>(agent.updates());
    auto last_sample = clock_type::now(), last_answer = clock_type::now(), last_silence_warning = clock_type::now();
    double wait_s = 0.0, wait_at_stats = 0.0;
    auto next_after = [&](std::uint64_t interval) { return interval == 0 ? 0 : (env_steps / interval + 1) * interval; };
    std::uint64_t next_metrics = next_after(tc.metrics_interval_steps()), next_eval = next_after(tc.eval_interval_steps()),
                  next_ckpt = next_after(tc.checkpoint_interval_steps());
    auto next_stats = t0, last_stats = t0, last_print = t0;
    double next_snapshot =
        tc.snapshot_interval_s() > 0 ? (std::floor(wall() / tc.snapshot_interval_s()) + 1) * tc.snapshot_interval_s() : 0;
    std::uint64_t updates_at_stats = static_cast<std::uint64_t>(agent.updates()), samples_at_stats = 0,
                  updates_at_print = updates_at_stats, steps_at_print = env_steps;
    msg::SampleBatch sb;
    msg::EpisodeBatch eb;
    msg::ActorStats as;
    msg::PriorityUpdate pu;
    std::uint64_t failed_priority_writes = 0;
    pu.schema_version(msg::TYPES_VERSION);
    skyforge::replay::Batch batch;
    std::vector<double> td_error;
    const sl::Mirror mirror = cfg.agent().mirror_augmentation() ? sl::Mirror(model) : sl::Mirror();
    skyforge::Rng mirror_rng(skyforge::derive_seed(cfg.seed(), 410));

    auto total_env_steps = [&] {
      std::uint64_t s = 0;
      for (const auto& [id, a] : actors) s += a.total();
      return s;
    };
    auto policy_lag = [&](double& mean, double& max) {
      mean = max = 0;
      int k = 0;
      for (const auto& [id, a] : actors) {
        if (!a.has_stats) continue;
        const double lag = static_cast<double>(agent.actor_updates()) - static_cast<double>(a.policy_version);
        mean += lag;
        max = std::max(max, lag);
        ++k;
      }
      if (k > 0) mean /= k;
    };
    auto publish_stats = [&](clock_type::time_point now) {
      const double dt = std::max(1e-6, std::chrono::duration<double>(now - last_stats).count());
      msg::LearnerStats s;
      s.schema_version(msg::TYPES_VERSION);
      s.updates(static_cast<std::uint64_t>(agent.updates()));
      s.updates_per_second(static_cast<double>(static_cast<std::uint64_t>(agent.updates()) - updates_at_stats) / dt);
      s.critic_loss(last_update.critic_loss);
      s.actor_loss(last_update.actor_loss);
      s.mean_q(last_update.mean_q);
      s.policy_version(static_cast<std::uint64_t>(agent.actor_updates()));
      double lag_mean = 0, lag_max = 0;
      policy_lag(lag_mean, lag_max);
      s.mean_policy_lag(lag_mean);
      s.max_policy_lag(lag_max);
      s.stage(static_cast<std::uint32_t>(curriculum.stage()));
      s.env_steps(env_steps);
      s.episodes(episodes);
      s.recent_return(recent_return);
      s.recent_success(recent_success);
      s.samples_per_second(static_cast<double>(samples_received - samples_at_stats) / dt);
      s.wait_fraction((wait_s - wait_at_stats) / dt);
      s.uptime_s(std::chrono::duration<double>(now - t0).count());
      std::uint32_t alive = 0, silent = 0;
      for (const auto& [id, a] : actors) {
        if (!a.has_stats) continue;
        (a.silent ? silent : alive) += 1;
      }
      s.actors_alive(alive);
      s.actors_silent(silent);
      stats_writer.write(s);
      last_stats = now;
      updates_at_stats = static_cast<std::uint64_t>(agent.updates());
      samples_at_stats = samples_received;
      wait_at_stats = wait_s;
    };

    while (!sd::stop_requested() && !stop_success && env_steps < tc.total_steps()) {
      if (tc.max_wall_time_s() > 0 && wall() >= tc.max_wall_time_s()) {
        spdlog::warn("max_wall_time_s reached");
        break;
      }
      // Episodes -> curriculum, run directory, env step count.
      bad_episodes.count_undecodable(episodes_reader);
      bad_stats.count_undecodable(actor_stats);
      bad_samples.count_undecodable(samples);
      while (episodes_reader.take(eb, ms(0))) {
        if (auto why = sd::validate(eb, num_stages)) {
          bad_episodes.reject(*why);
          continue;
        }
        auto& a = actors[eb.actor_id()];
        a.report(eb.instance(), eb.env_steps());
        for (std::size_t i = 0; i < eb.count(); ++i) {
          skyforge::sim::EpisodeSummary e;
          e.stage = static_cast<int>(eb.stage()[i]);
          e.end = static_cast<skyforge::sim::EpisodeEnd>(eb.end()[i]);
          e.episode_return = eb.episode_return()[i];
          e.steps = static_cast<int>(eb.steps()[i]);
          e.waypoints_reached = eb.waypoints_reached()[i];
          e.final_distance = eb.final_distance()[i];
          e.settled_error = e.final_distance;  // the wire carries the final distance only
          ++episodes;
          rec.episode(eb.env_steps(), e, static_cast<int>(eb.actor_id()));
          recent.push_back(e);
          if (recent.size() > 100) recent.pop_front();
          if (curriculum.record(e.stage, e.end == skyforge::sim::EpisodeEnd::kSuccess)) {
            spdlog::info("curriculum: promoted to {} after {} episodes", cfg.curriculum().stage(curriculum.stage()).name(),
                         episodes);
            publish_stage();
          }
        }
      }
      while (actor_stats.take(as, ms(0))) {
        if (as.schema_version() != msg::TYPES_VERSION) {
          bad_stats.reject("schema_version " + std::to_string(as.schema_version()));
          continue;
        }
        auto& a = actors[as.actor_id()];
        a.report(as.instance(), as.env_steps());
        a.policy_version = as.policy_version();
        a.has_stats = true;
        const auto heard = clock_type::now();
        if (a.silent)
          spdlog::info("liveness: actor {} back after {:.1f} s of silence", as.actor_id(),
                       std::chrono::duration<double>(heard - a.last_heard).count());
        a.silent = false;
        a.last_heard = heard;
      }
      // Liveness: an actor whose heartbeat stopped is reported once, within the timeout.
      for (auto& [id, a] : actors) {
        if (!a.has_stats || a.silent || sd::seconds_since(a.last_heard) <= dc.liveness_timeout_s()) continue;
        a.silent = true;
        spdlog::warn("liveness: actor {} silent for {:.1f} s (last policy version {})", id, sd::seconds_since(a.last_heard),
                     a.policy_version);
      }
      env_steps = total_env_steps();
      if (!recent.empty()) {
        double r = 0, s = 0, d = 0;
        for (const auto& e : recent) {
          r += e.episode_return;
          s += e.end == skyforge::sim::EpisodeEnd::kSuccess;
          d += e.settled_error;
        }
        const auto k = static_cast<double>(recent.size());
        recent_return = r / k;
        recent_success = s / k;
        recent_error = d / k;
      }

      // Keep requests outstanding; re-request when the replay went silent (e.g. restarted).
      // Requests written before the replay's reader matched would be lost (volatile), so none
      // are counted as outstanding while no replay is matched.
      // A request written while the replay's reader had not matched this writer yet is lost
      // (volatile: the reader starts after it), so requests that are not answered within
      // distributed.request_timeout_s are sent again; the replay keeps only the newest
      // requests_in_flight, so the repeats add no credit. Long silences are worth a warning.
      if (request_writer.matched() == 0 || samples.matched() == 0) outstanding = 0;
      if (outstanding > 0 && sd::seconds_since(last_sample) > dc.request_timeout_s()) {
        const double silent = sd::seconds_since(last_answer);
        if (silent > 10.0 && sd::seconds_since(last_silence_warning) > 10.0) {
          spdlog::warn("no samples from the replay for {:.0f} s: re-sending requests", silent);
          last_silence_warning = clock_type::now();
        } else {
          spdlog::debug("no samples from the replay for {:.1f} s: re-sending requests", silent);
        }
        outstanding = 0;
        last_sample = clock_type::now();
      }
      while (outstanding < dc.requests_in_flight() && request_writer.matched() > 0 && samples.matched() > 0) {
        msg::SampleRequest r;
        r.schema_version(msg::TYPES_VERSION);
        r.request_id(next_request_id++);
        r.batch_size(batch_size);
        r.num_batches(dc.batches_per_request());
        r.learner_version(static_cast<std::uint64_t>(agent.actor_updates()));
        if (request_writer.write(r) != sd::WriteResult::kOk) break;
        ++outstanding;
      }

      const auto w0 = clock_type::now();
      const bool got = samples.take(sb, ms(10));
      wait_s += sd::seconds_since(w0);
      if (got) {
        if (outstanding > 0) --outstanding;
        last_sample = last_answer = clock_type::now();
        if (auto why = sd::validate(sb, static_cast<std::uint32_t>(obs_dim), static_cast<std::uint32_t>(act_dim))) {
          bad_samples.reject(*why);
        } else {
          norm_mean.assign(sb.norm_mean().begin(), sb.norm_mean().end());
          norm_std.assign(sb.norm_std().begin(), sb.norm_std().end());
          replay_size = sb.replay_size();
          for (std::size_t k = 0; k < sb.num_batches() && !sd::stop_requested(); ++k) {
            sd::extract_minibatch(sb, k, batch);
            mirror.apply(batch, mirror_rng);
            sl::normalize_batch(batch, norm_mean, norm_std);
            last_update = agent.update(batch, prioritized ? &td_error : nullptr);
            if (prioritized) {
              for (double& e : td_error) e += 1e-6;
              pu.replay_instance(sb.replay_instance());
              pu.index(std::vector<std::uint64_t>(batch.index.begin(), batch.index.end()));
              pu.generation(std::vector<std::uint64_t>(batch.generation.begin(), batch.generation.end()));
              pu.priority(td_error);
              if (priority_writer.write(pu) != sd::WriteResult::kOk && failed_priority_writes++ == 0)
                spdlog::warn("learner: a priority update could not be written (the replay keeps the old priorities)");
            }
            if (static_cast<std::uint64_t>(agent.updates()) >= weights_at + dc.weights_every_updates()) {
              weights_at = static_cast<std::uint64_t>(agent.updates());
              publish_weights();
            }
          }
          samples_received += static_cast<std::uint64_t>(sb.num_batches()) * sb.batch_size();
        }
      }

      const auto now = clock_type::now();
      if (now >= next_stats) {
        publish_stats(now);
        next_stats = now + std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(dc.stats_period_s()));
      }
      if (env_steps >= next_metrics) {
        next_metrics = (env_steps / tc.metrics_interval_steps() + 1) * tc.metrics_interval_steps();
        rec.metrics({env_steps, episodes, static_cast<std::uint64_t>(agent.updates()), curriculum.stage(), recent_return,
                     recent_success, recent_error, last_update, replay_size, wall()});
      }
      if (tc.eval_interval_steps() > 0 && env_steps >= next_eval) {
        next_eval = (env_steps / tc.eval_interval_steps() + 1) * tc.eval_interval_steps();
        run_eval();
      }
      if (tc.checkpoint_interval_steps() > 0 && env_steps >= next_ckpt) {
        next_ckpt = (env_steps / tc.checkpoint_interval_steps() + 1) * tc.checkpoint_interval_steps();
        rec.checkpoint(snapshot(), std::to_string(env_steps));
        save_state();
      }
      if (tc.snapshot_interval_s() > 0 && wall() >= next_snapshot) {  // policies by wall time (bench_learning.sh)
        const double t = wall();
        next_snapshot = (std::floor(t / tc.snapshot_interval_s()) + 1) * tc.snapshot_interval_s();
        rec.checkpoint(snapshot(), "w" + std::to_string(std::llround(t * 1000)));
      }
      if (dc.learner_checkpoint_period_s() > 0 && sd::seconds_since(last_state) >= dc.learner_checkpoint_period_s())
        save_state();
      const double since = std::chrono::duration<double>(now - last_print).count();
      if (since >= tc.progress_interval_s()) {
        const double ups = static_cast<double>(static_cast<std::uint64_t>(agent.updates()) - updates_at_print) / since;
        const double sps = static_cast<double>(env_steps - steps_at_print) / since;
        double lag_mean = 0, lag_max = 0;
        policy_lag(lag_mean, lag_max);
        spdlog::info("step {}/{} ep {} ret {:.1f} succ {:.0f}% err {:.3f} m stage {} | upd {} ({:.0f}/s) {} steps/s "
                     "q {:.2f} | actors {} lag {:.0f} | {}",
                     sl::format_count(static_cast<double>(env_steps)), sl::format_count(static_cast<double>(tc.total_steps())),
                     episodes, recent_return, 100 * recent_success, recent_error, curriculum.stage() + 1,
                     sl::format_count(static_cast<double>(agent.updates())), ups, sl::format_count(sps), last_update.mean_q,
                     actors.size(), lag_mean, sl::format_duration(wall()));
        last_print = now;
        updates_at_print = static_cast<std::uint64_t>(agent.updates());
        steps_at_print = env_steps;
      }
    }
    const bool interrupted = sd::stop_requested();
    if (interrupted) spdlog::warn("interrupted: writing the final checkpoint");
    publish_weights();
    run_eval();
    const std::string final_path = rec.checkpoint(snapshot(), "final");
    save_state();
    publish_stats(clock_type::now());
    spdlog::info("done: {} env steps, {} episodes, {} updates in {}; policy {}; run dir {}; peak RSS {:.1f} MiB",
                 env_steps, episodes, agent.updates(), sl::format_duration(wall()), final_path, run_dir, sd::peak_rss_mib());
    return interrupted ? 130 : 0;
  });
}
