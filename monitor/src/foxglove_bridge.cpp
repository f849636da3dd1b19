#include "skyforge/monitor/foxglove_bridge.h"

#include <spdlog/spdlog.h>

#include <map>
#include <set>

#include "skyforge/monitor/foxglove_scene.h"
#include "skyforge/monitor/topic_taps.h"

namespace skyforge::monitor {
namespace {

using namespace std::chrono_literals;
using namespace taps;

constexpr std::uint32_t kFirstDerivedChannel = 1001;

std::uint64_t unix_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

// Channel i + 1 is topic i of the topic table, with its type's omgidl schema.
std::vector<FoxgloveChannel> topic_channels() {
  std::vector<FoxgloveChannel> out;
  const auto& topics = topic_table();
  for (std::size_t i = 0; i < topics.size(); ++i)
    out.push_back({static_cast<std::uint32_t>(i + 1), topics[i].name, "cdr", topics[i].type, dds::idl_source(), "omgidl"});
  return out;
}

}  // namespace

FoxgloveBridge::FoxgloveBridge(const Options& o, const std::string& host_port)
    : server_(host_port, "skyforge_monitor (domain " + std::to_string(o.domain) + ")") {
  auto channels = topic_channels();
  for (auto& c : derived_channels(kFirstDerivedChannel)) channels.push_back(std::move(c));
  server_.advertise(channels);
  spdlog::info("foxglove: serving {} channels at {} (Foxglove: Open connection, Foxglove WebSocket)", channels.size(), url());
  thread_ = std::thread([this, o] { run(o); });
}

FoxgloveBridge::~FoxgloveBridge() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  const auto c = server_.counters();
  spdlog::info("foxglove: {} connection(s), {} message(s) ({} bytes) sent, {} dropped, {} bad request(s)", c.connections,
               c.messages, c.bytes, c.dropped, c.bad_requests);
}

std::string FoxgloveBridge::url() const {
  const std::string host = server_.host();
  return "ws://" + (host.find(':') != std::string::npos ? "[" + host + "]" : host) + ":" + std::to_string(server_.port());
}

void FoxgloveBridge::run(Options o) {
  try {
    DiscoveryBook book;
    dds::Participant p(tool_domain(o, book, "skyforge_monitor_foxglove"));
    const auto& topics = topic_table();
    dds::TopicReader<msg::Evaluation> evaluations(p);
    dds::TopicReader<msg::LearnerStats> learner(p);
    std::map<std::string, std::unique_ptr<Tap>> taps;
    std::set<std::string> unreadable;
    msg::Evaluation eval;
    msg::LearnerStats stats;
    std::string cdr;
    while (!stop_ && !stop_requested()) {
      // Read a topic only while someone subscribes to it.
      const auto subscribed = server_.subscribed();
      for (std::size_t i = 0; i < topics.size(); ++i) {
        const bool want = subscribed.count(static_cast<std::uint32_t>(i + 1)) > 0;
        const auto& topic = topics[i].name;
        if (want && !taps.count(topic) && !unreadable.count(topic)) {
          try {
            taps.emplace(topic, make_tap(p, topic));
          } catch (const dds::DdsError& e) {  // secure mode: outside the monitor's permissions
            spdlog::warn("foxglove: cannot read {} ({}); its subscribers get nothing", topic, e.what());
            unreadable.insert(topic);
          }
        } else if (!want && taps.count(topic)) {
          taps.erase(topic);
        }
      }
      bool any = false;
      for (std::size_t i = 0; i < topics.size(); ++i) {
        auto it = taps.find(topics[i].name);
        if (it == taps.end()) continue;
        while (it->second->poll(0ms, false, nullptr, &cdr, nullptr)) {
          any = true;
          server_.publish(static_cast<std::uint32_t>(i + 1), unix_ns(), cdr, topics[i].latched);
        }
      }
      while (evaluations.take(eval, 0ms)) {
        any = true;
        const auto now = unix_ns();
        server_.publish(kFirstDerivedChannel, now, scene_update_json(eval, now), true);
        server_.publish(kFirstDerivedChannel + 1, now, poses_in_frame_json(eval, now), true);
        server_.publish(kFirstDerivedChannel + 3, now, evaluation_summary_json(eval), true);
      }
      while (learner.take(stats, 0ms)) {
        any = true;
        server_.publish(kFirstDerivedChannel + 2, unix_ns(), training_json(stats));
      }
      if (!any) std::this_thread::sleep_for(5ms);
    }
  } catch (const std::exception& e) {
    spdlog::error("foxglove: the bridge stopped: {}", e.what());
  }
}

}  // namespace skyforge::monitor
