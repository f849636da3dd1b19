#include "skyforge/monitor/monitor_state.h"

#include <algorithm>
#include <cstdio>

namespace skyforge::monitor {

bool MonitorState::on_actor(const msg::ActorStats& s, Clock::time_point t) {
  if (s.schema_version() != msg::TYPES_VERSION) return ++rejected_, false;
  actors_[s.actor_id()] = {s, t};
  return true;
}

bool MonitorState::on_replay(const msg::ReplayStats& s, Clock::time_point t) {
  if (s.schema_version() != msg::TYPES_VERSION) return ++rejected_, false;
  replay_ = Latest<msg::ReplayStats>{s, t};
  return true;
}

bool MonitorState::on_learner(const msg::LearnerStats& s, Clock::time_point t) {
  if (s.schema_version() != msg::TYPES_VERSION) return ++rejected_, false;
  learner_ = Latest<msg::LearnerStats>{s, t};
  return true;
}

void MonitorState::on_participant(const ParticipantEvent& e) {
  participants_[e.guid] = {e.name, e.status, e.when};
  if (!e.name.empty()) names_.insert(e.name);
}

std::vector<std::string> MonitorState::unheard_members(Clock::time_point now, double after_s) const {
  auto publishes_stats = [](const std::string& n) {
    return n == "skyforge_replay" || n == "skyforge_learner" || n.rfind("skyforge_actor_", 0) == 0;
  };
  std::vector<std::string> out;
  for (const auto& [guid, p] : participants_)
    if (p.status == "discovered" && publishes_stats(p.name) && !heard_.count(guid) &&
        std::chrono::duration<double>(now - p.since).count() >= after_s)
      out.push_back(p.name);
  std::sort(out.begin(), out.end());
  return out;
}

// Plain mode lets anyone on the domain write; each rise is warned about once.
std::optional<std::string> MonitorState::foreign_warning(const std::string& who, std::uint32_t writers,
                                                         std::uint64_t messages) {
  auto& seen = foreign_seen_[who];
  if (messages <= seen) return std::nullopt;
  const std::string text = who + " ignored " + std::to_string(messages) + " messages from " +
                           std::to_string(writers) + " participant(s) other than the learner it is bound to (" +
                           std::to_string(messages - seen) +
                           " since the last warning): someone else is writing on the run's control topics";
  seen = messages;
  return text;
}

std::string MonitorState::summary() const {
  return "monitor: participants=" + std::to_string(names_.size()) + " actors=" + std::to_string(actors_.size()) +
         " replay=" + (replay_ ? "yes" : "no") + " learner=" + (learner_ ? "yes" : "no") +
         " rejected=" + std::to_string(rejected_);
}

namespace {

std::string age(Clock::time_point now, Clock::time_point heard) {
  const double a = std::chrono::duration<double>(now - heard).count();
  char buf[48];
  std::snprintf(buf, sizeof buf, "[%.1f s ago%s]", a, a > kStaleAfterS ? " STALE" : "");
  return buf;
}
}  // namespace

std::string MonitorState::render(Clock::time_point now, double uptime, int domain) const {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "skyforge_monitor  domain %d  up %.1f s  rejected samples %llu\n", domain, uptime,
                static_cast<unsigned long long>(rejected_));
  out += line;
  std::string parts;
  std::size_t alive = 0;
  for (const auto& [guid, p] : participants_) {
    if (!parts.empty()) parts += ", ";
    parts += p.name.empty() ? "(unnamed)" : p.name;
    if (p.status == "discovered")
      ++alive;
    else
      parts += " (" + p.status + ")";
  }
  out += "participants (" + std::to_string(alive) + " alive): " + (parts.empty() ? "none" : parts) + "\n";
  if (learner_) {
    const auto& s = learner_->sample;
    std::snprintf(line, sizeof line,
                  "learner  updates %llu (%.1f/s)  critic %.4g  actor %.4g  Q %.4g  policy v%llu  lag %.1f (max %.0f)"
                  "  stage %u  env steps %llu  success %.2f  ",
                  static_cast<unsigned long long>(s.updates()), s.updates_per_second(), s.critic_loss(),
                  s.actor_loss(), s.mean_q(), static_cast<unsigned long long>(s.policy_version()),
                  s.mean_policy_lag(), s.max_policy_lag(), s.stage(), static_cast<unsigned long long>(s.env_steps()),
                  s.recent_success());
    out += line + age(now, learner_->heard) + "\n";
  } else {
    out += "learner  not heard\n";
  }
  if (replay_) {
    const auto& s = replay_->sample;
    const long long backlog =
        static_cast<long long>(s.updates_scheduled()) - static_cast<long long>(s.updates_served());
    std::snprintf(line, sizeof line,
                  "replay   size %llu  inserted %llu  insert %.1f/s  sample %.1f/s  rejected %llu  accepting %s"
                  "  backlog %lld  ",
                  static_cast<unsigned long long>(s.size()), static_cast<unsigned long long>(s.inserted()),
                  s.insert_rate(), s.sample_rate(), static_cast<unsigned long long>(s.rejected()),
                  s.accepting() ? "yes" : "no", backlog);
    out += line + age(now, replay_->heard) + "\n";
  } else {
    out += "replay   not heard\n";
  }
  if (actors_.empty()) out += "actors   none heard\n";
  for (const auto& [id, a] : actors_) {
    const auto& s = a.sample;
    std::snprintf(line, sizeof line,
                  "actor %-3u %.1f steps/s  env steps %llu  episodes %llu  return %.3g  success %.2f  policy v%llu"
                  "  stage %u  weights p99 %.1f ms  flow wait %.2f  ",
                  id, s.steps_per_second(), static_cast<unsigned long long>(s.env_steps()),
                  static_cast<unsigned long long>(s.episodes()), s.mean_return(), s.success_rate(),
                  static_cast<unsigned long long>(s.policy_version()), s.stage(), s.weights_latency_p99_ms(),
                  s.flow_wait_fraction());
    out += line + age(now, a.heard) + "\n";
  }
  return out;
}

}  // namespace skyforge::monitor
