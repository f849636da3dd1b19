// skyforge_monitor --foxglove [HOST:]PORT: a run, live in Foxglove (Open connection, Foxglove
// WebSocket, ws://HOST:PORT). FoxgloveServer (foxglove_server.h) speaks the protocol; this
// bridge joins the domain with a participant of its own (skyforge_monitor_foxglove, on its own
// thread) and advertises
//   - every Skyforge topic as a channel (cdr, the omgidl schema of its type: the text of
//     idl/skyforge.idl), read from DDS only while some client subscribes to it, the reliable
//     data topics best effort as every observer does (topic_tools.h); the latched topics
//     (weights, stage, evaluations) are latched for later subscribers too;
//   - the derived channels of foxglove_scene.h (the newest evaluation in 3-D, its poses, and
//     numbers for plots), fed from the evaluations and the learner's stats, read all along.
// A client coming or going changes nothing for the run. In secure mode a topic outside the
// monitor's permissions cannot be read: its subscribers get nothing, and the log says so once.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "skyforge/monitor/foxglove_server.h"
#include "skyforge/monitor/monitor_node.h"

namespace skyforge::monitor {

class FoxgloveBridge {
 public:
  // Listens at once (a bad address or a port in use: UsageError, exit code 2, before the
  // monitor joins the domain), then joins the domain on its own thread until destroyed.
  FoxgloveBridge(const Options& o, const std::string& host_port);
  ~FoxgloveBridge();
  FoxgloveBridge(const FoxgloveBridge&) = delete;
  FoxgloveBridge& operator=(const FoxgloveBridge&) = delete;
  // ws://HOST:PORT (the port it got, for PORT 0).
  std::string url() const;
  FoxgloveServer::Counters counters() const { return server_.counters(); }

 private:
  void run(Options o);
  FoxgloveServer server_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace skyforge::monitor
