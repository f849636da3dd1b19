// skyforge_monitor: the live monitor of a run (monitor/include/skyforge/monitor/monitor_node.h), and the topic
// tools --echo, --list, --record, --replay (monitor/include/skyforge/monitor/topic_tools.h). The monitor prints a
// one-line summary on exit, which scripts grep:
//   monitor: participants=<distinct names> actors=<n> replay=<yes|no> learner=<yes|no> rejected=<n>
// With --http [HOST:]PORT it also serves the live dashboard (monitor/include/skyforge/monitor/dashboard.h), with
// --foxglove [HOST:]PORT the run to Foxglove (monitor/include/skyforge/monitor/foxglove_bridge.h).
#include <cstdio>

#include "skyforge/monitor/dashboard.h"
#include "skyforge/monitor/foxglove_bridge.h"
#include "skyforge/monitor/monitor_node.h"
#include "skyforge/monitor/topic_tools.h"
#include "skyforge/common/log.h"
#include "skyforge/common/process.h"

int main(int argc, char** argv) {
  namespace sm = skyforge::monitor;
  CLI::App app{"skyforge_monitor: live view of a Skyforge training run (DDS stats topics and participants)"};
  app.option_defaults()->always_capture_default();  // --help shows every default
  sm::Options opt;
  sm::add_options(app, opt);
  sm::TopicToolOptions tools;
  sm::add_topic_tool_options(app, tools);
  CLI11_PARSE(app, argc, argv);
  return skyforge::run_main<sm::UsageError>("skyforge_monitor", [&] {
    try {
      skyforge::init_logging(opt.log_level);
    } catch (const std::invalid_argument& e) {
      throw sm::UsageError(e.what());
    }
    skyforge::install_stop_signals();
    if (tools.any()) return sm::run_topic_tool(tools, opt);
    std::string summary;
    int rc = 0;
    {
      // Bound before the node joins the domain (a port in use fails at once, exit code 2), and
      // declared before it, so it outlives the node that feeds it.
      std::unique_ptr<sm::Dashboard> dashboard;
      if (!opt.http.empty()) dashboard = std::make_unique<sm::Dashboard>(opt.http, opt.domain);
      std::unique_ptr<sm::FoxgloveBridge> foxglove;
      if (!opt.foxglove.empty()) foxglove = std::make_unique<sm::FoxgloveBridge>(opt, opt.foxglove);
      sm::MonitorNode node(opt);  // the readers and the participant are deleted before the summary
      if (dashboard) node.set_observer(dashboard.get());
      rc = node.run();
      summary = node.state().summary();
    }
    std::printf("%s\n", summary.c_str());
    std::fflush(stdout);
    return rc;
  });
}
