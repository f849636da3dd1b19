// skyforge_monitor --http HOST:PORT: the live dashboard. A web page (monitor/dashboard/
// index.html with the vendored uPlot charts, all embedded in the binary, so it works from any
// directory) and its JSON, /api/state (MonitorState now) and /api/history (MonitorHistory: every
// stats field over the run), served by cpp-httplib on a thread of its own. The monitor loop feeds
// it as a StatsObserver; both sides share the state and the history under one mutex, held only
// to apply one sample or to render one answer. It reads nothing but what the monitor takes from
// the stats topics and discovery.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "skyforge/monitor/listen_address.h"
#include "skyforge/monitor/monitor_history.h"
#include "skyforge/monitor/monitor_observer.h"
#include "skyforge/monitor/monitor_state.h"

namespace httplib {
class Server;
}

namespace skyforge::monitor {

class Dashboard : public StatsObserver {
 public:
  // Binds at once, so a bad address or a port in use is a UsageError (exit code 2) before the
  // monitor joins the domain; then serves until destroyed.
  Dashboard(const std::string& host_port, int domain);
  ~Dashboard() override;
  Dashboard(const Dashboard&) = delete;
  Dashboard& operator=(const Dashboard&) = delete;

  std::string url() const;

  void on_actor(const msg::ActorStats& s, Clock::time_point t) override;
  void on_replay(const msg::ReplayStats& s, Clock::time_point t) override;
  void on_learner(const msg::LearnerStats& s, Clock::time_point t) override;
  void on_participant(const ParticipantEvent& e) override;
  void on_evaluation(const msg::Evaluation& e, Clock::time_point t) override;

  // The JSON answers as served now: /api/state (with the newest evaluation), /api/history,
  // /api/evaluations (every evaluation so far, and the newest one's first-trial flight).
  std::string state_json() const;
  std::string history_json() const;
  std::string evaluations_json() const;

 private:
  double since_start(Clock::time_point t) const { return std::chrono::duration<double>(t - t0_).count(); }

  const Clock::time_point t0_ = Clock::now();
  const int domain_;
  HostPort where_;
  mutable std::mutex mu_;
  MonitorState state_;
  MonitorHistory history_;
  std::vector<std::string> evaluations_;  // each as JSON, without its trajectory, oldest first
  std::string trajectory_;                // the newest evaluation's flight, JSON ("null": none yet)
  std::unique_ptr<httplib::Server> server_;
  std::atomic<bool> listen_returned_{false};
  std::thread thread_;
};

}  // namespace skyforge::monitor
