#include "skyforge/replay/flow_gate.h"

namespace skyforge::replay {

void FlowGate::learner_heard(time_point now) {
  heard_ = true;
  last_heard_ = now;
}

FlowGate::Decision FlowGate::decide(std::uint64_t scheduled, std::uint64_t served, time_point now) {
  Decision d;
  d.backlog = cfg_.limits.backlog(scheduled, served);
  d.learner_absent =
      heard_ && std::chrono::duration<double>(now - last_heard_).count() > cfg_.liveness_timeout_s;
  d.changed = d.learner_absent != absent_;
  absent_ = d.learner_absent;
  if (absent_) was_absent_ = true;
  const bool fly_on = d.learner_absent && cfg_.keep_flying && (cfg_.outage_backlog == 0 || d.backlog < cfg_.outage_backlog);
  d.accept = cfg_.limits.backlog_allows(scheduled, served) || fly_on;
  return d;
}

std::uint64_t FlowGate::served_for_return(std::uint64_t scheduled, std::uint64_t served) {
  if (was_absent_ && cfg_.forgive_beyond > 0 && scheduled > served && scheduled - served > cfg_.forgive_beyond)
    served = scheduled - cfg_.forgive_beyond;
  was_absent_ = false;
  return served;
}

}  // namespace skyforge::replay
