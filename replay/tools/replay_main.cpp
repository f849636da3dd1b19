// skyforge_replay: the replay server. Subscribes to transition batches, validates every sample
// (schema version, dimensions, sizes, finite and sane values) and stores the good ones in the
// replay core; rejects and counts the rest (rate-limited log); publishes ReplayStats.
// Serving mini-batches to the learner over DDS is the next step (issue 4).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>

#include "skyforge/common/config.h"
#include "skyforge/common/log.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/validate.h"
#include "skyforge/idl/skyforgePubSubTypes.h"
#include "skyforge/replay/replay.h"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skyforge_replay: the Skyforge replay server (DDS)"};
  std::string config_path, qos_file = skyforge::dds::qos_file_from_env("deploy/qos/skyforge_qos.xml"),
                           log_level = "info";
  std::vector<std::string> sets;
  int domain = 0;
  double stats_period = 1.0, duration = 0.0;
  app.add_option("-c,--config", config_path, "Experiment config (protobuf text format)");
  app.add_option("--set", sets, "Config snippet laid over the file (repeatable)");
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--qos", qos_file, "QoS profile file (default: $SKYFORGE_QOS_FILE or deploy/qos/skyforge_qos.xml)");
  app.add_option("--stats-period", stats_period, "Seconds between ReplayStats messages")->check(CLI::Range(0.01, 3600.0));
  app.add_option("--duration", duration, "Stop after this many seconds (0 = until SIGINT/SIGTERM)")->check(CLI::Range(0.0, 1e9));
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off");
  CLI11_PARSE(app, argc, argv);

  try {
    skyforge::init_logging(log_level);
    const auto cfg = skyforge::load_experiment(config_path, sets);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);

    const skyforge::replay::ReplayConfig rc =
        skyforge::replay::replay_config(cfg.replay(), cfg.env().observe_acceleration() ? 13 : 10, 3);
    skyforge::replay::ReplayBuffer buffer(rc);

    namespace sd = skyforge::dds;
    namespace msg = skyforge::msg;
    sd::DomainOptions opt;
    opt.domain_id = domain;
    opt.profiles_file = qos_file;
    opt.name = "skyforge_replay";
    sd::Participant participant(opt);
    sd::Reader<msg::TransitionBatch, msg::TransitionBatchPubSubType> reader(participant, sd::kTransitionsTopic,
                                                                            "transitions_reader");
    sd::Writer<msg::ReplayStats, msg::ReplayStatsPubSubType> stats_writer(participant, sd::kReplayStatsTopic,
                                                                          "stats_writer");
    sd::TransitionLimits limits;
    limits.obs_dim = static_cast<std::uint32_t>(rc.obs_dim);
    limits.action_dim = static_cast<std::uint32_t>(rc.action_dim);
    spdlog::info("replay server on domain {}: capacity {}, obs {} action {}, QoS {}", domain, rc.capacity, rc.obs_dim,
                 rc.action_dim, qos_file);

    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    auto next_stats = t0, last_stats = t0;
    auto last_reject_log = t0 - std::chrono::hours(1);
    std::uint64_t rejected = 0, rejected_since_log = 0, inserted_at_stats = 0, sampled_at_stats = 0;
    std::vector<float> done;
    msg::TransitionBatch b;
    auto publish_stats = [&](clock::time_point now) {
      const auto st = buffer.stats();
      const double dt = std::max(1e-6, std::chrono::duration<double>(now - last_stats).count());
      last_stats = now;
      msg::ReplayStats s;
      s.schema_version(msg::TYPES_VERSION);
      s.size(st.size);
      s.inserted(st.inserted);
      s.sampled(st.sampled);
      s.insert_rate(static_cast<double>(st.inserted - inserted_at_stats) / dt);
      s.sample_rate(static_cast<double>(st.sampled - sampled_at_stats) / dt);
      s.rejected(rejected);
      s.insert_waits(st.insert_waits);
      s.sample_waits(st.sample_waits);
      stats_writer.write(s);
      inserted_at_stats = st.inserted;
      sampled_at_stats = st.sampled;
    };
    while (!g_stop) {
      const auto now = clock::now();
      if (duration > 0 && std::chrono::duration<double>(now - t0).count() >= duration) break;
      if (now >= next_stats) {
        publish_stats(now);
        next_stats = now + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(stats_period));
      }
      if (!reader.take(b, std::chrono::milliseconds(50))) continue;
      if (const auto why = sd::validate(b, limits)) {
        ++rejected;
        ++rejected_since_log;
        if (now - last_reject_log >= std::chrono::seconds(1)) {
          spdlog::warn("rejected transition batch from actor {} (seq {}): {} ({} rejected since the last report)",
                       b.actor_id(), b.seq(), *why, rejected_since_log);
          last_reject_log = now;
          rejected_since_log = 0;
        }
        continue;
      }
      done.resize(b.count());
      for (std::size_t i = 0; i < done.size(); ++i) done[i] = static_cast<float>(b.done()[i]);
      const auto st = buffer.insert(b.count(), b.obs(), b.action(), b.reward(), b.next_obs(), done, std::chrono::seconds(1));
      if (st != skyforge::replay::Status::kOk) spdlog::warn("replay insert timed out (rate limiter): batch dropped");
    }
    publish_stats(clock::now());
    const auto st = buffer.stats();
    spdlog::info("replay server stopping: {} transitions stored, {} batches rejected", st.inserted, rejected);
    return 0;
  } catch (const skyforge::ConfigError& e) {
    std::fprintf(stderr, "skyforge_replay: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skyforge_replay: error: %s\n", e.what());
    return 1;
  }
}
