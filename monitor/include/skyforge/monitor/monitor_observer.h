// What MonitorNode hands on, besides its own MonitorState: every stats sample it takes (accepted
// or not, as MonitorState sees them) and every participant event, on the monitor's thread.
// The dashboard (monitor/include/skyforge/monitor/dashboard.h) is one; it must not block.
#pragma once

#include "skyforge/monitor/monitor_state.h"

namespace skyforge::monitor {

class StatsObserver {
 public:
  virtual ~StatsObserver() = default;
  virtual void on_actor(const msg::ActorStats& s, Clock::time_point t) = 0;
  virtual void on_replay(const msg::ReplayStats& s, Clock::time_point t) = 0;
  virtual void on_learner(const msg::LearnerStats& s, Clock::time_point t) = 0;
  virtual void on_participant(const ParticipantEvent& e) = 0;
  // A valid in-run evaluation (skyforge/evaluations), with its first trial's flight.
  virtual void on_evaluation(const msg::Evaluation& e, Clock::time_point t) = 0;
};

}  // namespace skyforge::monitor
