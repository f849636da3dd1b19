#include "skyforge/monitor/topic_tools.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "skyforge/common/checkpoint.h"
#include "skyforge/common/process.h"
#include "skyforge/monitor/recording.h"
#include "skyforge/monitor/topic_fields.h"
#include "skyforge/monitor/topic_taps.h"

namespace skyforge::monitor {
namespace {

using namespace std::chrono_literals;
using namespace taps;

// ---- --echo ----

int echo(const TopicToolOptions& t, const Options& o) {
  const std::string topic = resolve_topic(t.echo);
  DiscoveryBook book;
  dds::Participant p(tool_domain(o, book, "skyforge_monitor_echo"));
  auto tap = make_tap(p, topic);
  const Deadline deadline(o.duration_s);
  const auto t0 = Clock::now();
  long n = 0;
  std::string json;
  PeerId from{};
  while (!stop_requested() && !deadline.passed() && (t.count == 0 || n < t.count)) {
    if (!tap->poll(100ms, t.full, &json, nullptr, &from)) continue;
    JsonObject line;
    line.field("t_s", std::round(seconds_since(t0) * 1e3) / 1e3).field("topic", topic).field("writer", book.name_of(from));
    line.raw("sample", json);
    std::printf("%s\n", line.str().c_str());
    std::fflush(stdout);
    ++n;
  }
  spdlog::info("echo: {} sample(s) of {} in {:.1f} s, {} undecodable", n, topic, seconds_since(t0), tap->undecodable());
  // --count N not reached before --duration: say so in the exit code (1), so scripts notice.
  return t.count > 0 && n < t.count && !stop_requested() ? kExitFailure : kExitOk;
}

// ---- --list ----

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out.empty() ? "-" : out;
}

int list(const Options& o) {
  DiscoveryBook book;
  dds::Participant p(tool_domain(o, book, "skyforge_monitor_list"));
  const double wait_s = o.duration_s > 0 ? o.duration_s : 3.0;
  const Deadline deadline(wait_s);
  while (!stop_requested() && !deadline.passed()) std::this_thread::sleep_for(50ms);
  auto seen = book.endpoints();
  std::vector<std::string> topics = all_topics();
  for (const auto& [name, e] : seen)
    if (std::find(topics.begin(), topics.end(), name) == topics.end()) topics.push_back(name);
  auto names = [&](const std::map<rtps::GUID_t, PeerId>& side) {
    std::vector<std::string> v;
    for (const auto& [guid, peer] : side) v.push_back(book.name_of(peer));
    std::sort(v.begin(), v.end());
    return join(v);
  };
  std::printf("%-28s %-32s %-12s %s\n", "topic", "type", "QoS", "writers | readers");
  for (const auto& topic : topics) {
    std::string type = "?", profile = "-";
    if (const TopicInfo* info = topic_info(topic)) {
      type = info->type;
      profile = info->writer_profile.substr(0, info->writer_profile.find('_'));
    }
    auto it = seen.find(topic);
    const std::string writers = it == seen.end() ? "-" : names(it->second.writers);
    const std::string readers = it == seen.end() ? "-" : names(it->second.readers);
    if (it != seen.end() && type == "?") type = it->second.type;
    std::printf("%-28s %-32s %-12s %s | %s\n", topic.c_str(), type.c_str(), profile.c_str(), writers.c_str(),
                readers.c_str());
  }
  std::fflush(stdout);
  return kExitOk;
}

}  // namespace

std::string resolve_topic(const std::string& name) {
  const auto topics = all_topics();
  for (const auto& t : topics)
    if (name == t || name == t.substr(t.find('/') + 1)) return t;
  throw UsageError("unknown topic '" + name + "'; the topics are: " + join(topics));
}

void add_topic_tool_options(CLI::App& app, TopicToolOptions& o) {
  app.add_option("--echo", o.echo, "Print each sample of TOPIC (e.g. actor_stats) as one JSON line, then exit");
  app.add_option("--count", o.count, "With --echo or --record: stop after N samples (0: no limit)")
      ->check(CLI::Range(0L, 1000000000L))
      ->default_val(0);
  app.add_flag("--full", o.full, "With --echo: print every element of long arrays (default: a summary above 8)");
  app.add_flag("--list", o.list,
               "Print the topics, their types and the writers and readers seen within --duration (default 3 s), then "
               "exit");
  app.add_option("--record", o.record,
                 "Record samples with their arrival times to FILE, an MCAP file (until --duration/--count/Ctrl-C)");
  app.add_option("--topics", o.topics,
                 "With --record: the topics to record, comma separated, or 'all' (default: actor_stats, replay_stats, "
                 "learner_stats, curriculum_stage)")
      ->delimiter(',');
  app.add_option("--replay", o.replay,
                 "Publish the samples of a --record FILE (MCAP, or SKYREC01 of earlier versions) again on --domain, with "
                 "their timing");
  app.add_option("--speed", o.speed, "With --replay: time factor (2 = twice as fast, 0 = no waiting)")
      ->check(CLI::Range(0.0, 1e6))
      ->default_val(1.0);
}

int run_topic_tool(const TopicToolOptions& t, const Options& o) {
  const int tools = !t.echo.empty() + t.list + !t.record.empty() + !t.replay.empty();
  if (tools > 1) throw UsageError("--echo, --list, --record and --replay exclude each other");
  if (!t.topics.empty() && t.record.empty()) throw UsageError("--topics goes with --record");
  if (!t.echo.empty()) return echo(t, o);
  if (t.list) return list(o);
  if (!t.record.empty()) return record_topics(t, o);
  return replay_recording(t, o);
}

}  // namespace skyforge::monitor
