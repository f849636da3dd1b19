#include "topic_tools.h"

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
#include "topic_fields.h"

namespace skyforge::monitor {
namespace {

using namespace std::chrono_literals;
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

constexpr char kMagic[8] = {'S', 'K', 'Y', 'R', 'E', 'C', '0', '1'};

PeerId peer_of(const rtps::GuidPrefix_t& p) {
  PeerId id{};
  std::copy(std::begin(p.value), std::end(p.value), id.begin());
  return id;
}

// Who is on the domain: participant names by GUID prefix, and every endpoint's topic, type and
// participant (Fast DDS's discovery callbacks, called on its own threads).
class DiscoveryBook : public fdds::DomainParticipantListener {
 public:
  struct Endpoints {
    std::string type;
    std::map<rtps::GUID_t, PeerId> writers, readers;
  };

  void on_participant_discovery(fdds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status != rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) return;  // keep the names of the gone
    std::lock_guard<std::mutex> lock(mu_);
    names_[peer_of(info.info.m_guid.guidPrefix)] = info.info.m_participantName.to_string();
  }
  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    note(info.info.topicName().to_string(), info.info.typeName().to_string(), info.info.guid(),
         info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER, true);
  }
  void on_subscriber_discovery(fdds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    note(info.info.topicName().to_string(), info.info.typeName().to_string(), info.info.guid(),
         info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER, false);
  }

  std::string name_of(const PeerId& p) const {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = names_.find(p);
    return it == names_.end() ? to_string(p) : it->second;
  }
  std::map<std::string, Endpoints> endpoints() const {
    std::lock_guard<std::mutex> lock(mu_);
    return endpoints_;
  }

 private:
  void note(const std::string& topic, const std::string& type, const rtps::GUID_t& guid, bool removed, bool writer) {
    std::lock_guard<std::mutex> lock(mu_);
    auto& e = endpoints_[topic];
    if (e.type.empty()) e.type = type;
    auto& side = writer ? e.writers : e.readers;
    if (removed)
      side.erase(guid);
    else
      side[guid] = peer_of(guid.guidPrefix);
  }

  mutable std::mutex mu_;
  std::map<PeerId, std::string> names_;
  std::map<std::string, Endpoints> endpoints_;
};

dds::DomainOptions tool_domain(const Options& o, DiscoveryBook& book, const char* name) {
  dds::DomainOptions d;
  d.domain_id = o.domain;
  d.profiles_file = o.qos_file;
  d.participant_profile = o.profile;
  d.name = name;
  d.listener = &book;
  if (!o.security_dir.empty()) {
    d.security_dir = o.security_dir;
    d.role = "monitor";
  }
  return d;
}

// Readers of the reliable data topics read best effort (the file comment says why).
const char* observer_profile(const char* reader_profile) {
  return std::strcmp(reader_profile, "transitions_reader") == 0 ? "observer_reader" : reader_profile;
}

// A reader of one topic, whatever its type: hands each valid sample to the callbacks.
class Tap {
 public:
  virtual ~Tap() = default;
  virtual const char* topic() const = 0;
  // Takes one sample if there is one within `timeout`: its JSON and CDR bytes as asked.
  virtual bool poll(std::chrono::milliseconds timeout, bool full, std::string* json, std::string* cdr, PeerId* from) = 0;
  virtual std::uint64_t undecodable() const = 0;
};

template <class T>
class TapOf final : public Tap {
  using Topic = dds::TopicOf<T>;

 public:
  explicit TapOf(dds::Participant& p) : p_(p), reader_(p, Topic::name, observer_profile(Topic::reader_profile)) {}
  const char* topic() const override { return Topic::name; }
  bool poll(std::chrono::milliseconds timeout, bool full, std::string* json, std::string* cdr, PeerId* from) override {
    if (!reader_.take(sample_, timeout, from)) return false;
    if (json) *json = sample_json(sample_, full);
    if (cdr) {
      rtps::SerializedPayload_t payload(type_.getSerializedSizeProvider(&sample_)());
      if (!type_.serialize(&sample_, &payload)) throw std::runtime_error(std::string("cannot encode a sample of ") + topic());
      cdr->assign(reinterpret_cast<const char*>(payload.data), payload.length);
    }
    return true;
  }
  std::uint64_t undecodable() const override {
    const auto* c = p_.decode_counter(Topic::name);
    return c ? c->undecodable() : 0;
  }

 private:
  dds::Participant& p_;
  dds::Reader<T, typename Topic::PubSub> reader_;
  typename Topic::PubSub type_;  // encodes samples for --record
  T sample_;
};

std::unique_ptr<Tap> make_tap(dds::Participant& p, const std::string& topic) {
  std::unique_ptr<Tap> tap;
  for_each_type([&](auto tag) {
    using T = typename decltype(tag)::type;
    if (!tap && topic == dds::TopicOf<T>::name) tap = std::make_unique<TapOf<T>>(p);
  });
  return tap;
}

std::vector<std::string> all_topics() {
  std::vector<std::string> out;
  for_each_type([&](auto tag) { out.emplace_back(dds::TopicOf<typename decltype(tag)::type>::name); });
  return out;
}

// What a dashboard or a later look needs, a few samples a second: the stats, the stage and the
// evaluations (the data topics carry about 100 MB a second: --topics all).
std::vector<std::string> default_record_topics() {
  return {dds::kActorStatsTopic, dds::kReplayStatsTopic, dds::kLearnerStatsTopic, dds::kStageTopic,
          dds::kEvaluationsTopic};
}

struct Deadline {
  explicit Deadline(double s) : end(s > 0 ? Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s)) : Clock::time_point::max()) {}
  bool passed() const { return Clock::now() >= end; }
  Clock::time_point end;
};

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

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
    for_each_type([&](auto tag) {
      using T = typename decltype(tag)::type;
      if (topic == dds::TopicOf<T>::name) {
        type = typename dds::TopicOf<T>::PubSub().getName();
        profile = dds::TopicOf<T>::writer_profile;
        profile = profile.substr(0, profile.find('_'));
      }
    });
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

// ---- --record ----

void put_u32(std::string& s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s += static_cast<char>((v >> (8 * i)) & 0xff);
}
void put_u64(std::string& s, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) s += static_cast<char>((v >> (8 * i)) & 0xff);
}
std::uint64_t get_le(const char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}

int record(const TopicToolOptions& t, const Options& o) {
  std::vector<std::string> topics;
  const bool all = t.topics.size() == 1 && t.topics[0] == "all";
  for (const auto& name : all ? all_topics() : t.topics.empty() ? default_record_topics() : t.topics)
    topics.push_back(resolve_topic(name));
  std::ofstream out(t.record, std::ios::binary | std::ios::trunc);
  if (!out) throw UsageError("cannot write --record file " + t.record);
  std::string header(kMagic, sizeof kMagic);
  put_u32(header, msg::TYPES_VERSION);
  put_u32(header, 0);
  out.write(header.data(), static_cast<std::streamsize>(header.size()));

  DiscoveryBook book;
  dds::Participant p(tool_domain(o, book, "skyforge_monitor_record"));
  std::vector<std::unique_ptr<Tap>> taps;
  for (const auto& topic : topics) taps.push_back(make_tap(p, topic));
  spdlog::info("recording {} topic(s) to {}", taps.size(), t.record);
  const Deadline deadline(o.duration_s);
  const auto t0 = Clock::now();
  std::map<std::string, std::uint64_t> counts;
  std::uint64_t n = 0;
  std::string cdr, body, rec;
  while (!stop_requested() && !deadline.passed() && (t.count == 0 || static_cast<long>(n) < t.count)) {
    bool any = false;
    for (auto& tap : taps) {
      while (tap->poll(0ms, false, nullptr, &cdr, nullptr)) {
        any = true;
        const auto ns = static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count());
        body.clear();
        put_u64(body, ns);
        const std::string topic = tap->topic();
        body += static_cast<char>(topic.size() & 0xff);
        body += static_cast<char>((topic.size() >> 8) & 0xff);
        body += topic;
        body += cdr;
        rec.clear();
        put_u32(rec, static_cast<std::uint32_t>(body.size()));
        put_u32(rec, crc32c(body));
        rec += body;
        out.write(rec.data(), static_cast<std::streamsize>(rec.size()));
        ++counts[topic];
        ++n;
      }
    }
    out.flush();  // a killed recorder keeps what it wrote (the last record may be cut short)
    if (!out) throw std::runtime_error("cannot write " + t.record);
    if (!any) std::this_thread::sleep_for(2ms);
  }
  std::string summary;
  for (const auto& [topic, c] : counts) summary += fmt::format("{}{} {}", summary.empty() ? "" : ", ", topic, c);
  spdlog::info("recorded {} sample(s) in {:.1f} s to {}{}", n, seconds_since(t0), t.record,
               summary.empty() ? "" : ": " + summary);
  return kExitOk;
}

// ---- --replay ----

class Pub {
 public:
  virtual ~Pub() = default;
  virtual int matched() const = 0;
  // Decodes `cdr` and publishes it; false when it does not decode.
  virtual bool publish(const std::string& cdr) = 0;
};

template <class T>
class PubOf final : public Pub {
  using Topic = dds::TopicOf<T>;

 public:
  explicit PubOf(dds::Participant& p) : writer_(p) {}
  int matched() const override { return writer_.matched(); }
  bool publish(const std::string& cdr) override {
    rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(cdr.size()));
    std::memcpy(payload.data, cdr.data(), cdr.size());
    payload.length = static_cast<std::uint32_t>(cdr.size());
    if (!type_.deserialize(&payload, &sample_)) return false;
    return writer_.write(sample_) == dds::WriteResult::kOk;
  }

 private:
  dds::TopicWriter<T> writer_;
  dds::SafeType<typename Topic::PubSub> type_;  // decodes records; never throws on a bad encoding
  T sample_;
};

struct Record {
  std::uint64_t ns = 0;
  std::string topic, cdr;
};

// Every well-formed record of the file, in order; counts the rest.
std::vector<Record> read_records(const std::string& path, std::uint64_t& bad, bool& cut_short) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError("cannot read --replay file " + path);
  std::ostringstream buf;
  buf << in.rdbuf();
  const std::string data = buf.str();
  if (data.size() < 16 || std::memcmp(data.data(), kMagic, sizeof kMagic) != 0)
    throw UsageError(path + " is not a Skyforge recording (skyforge_monitor --record)");
  const auto version = static_cast<std::uint32_t>(get_le(data.data() + 8, 4));
  if (version != msg::TYPES_VERSION)
    throw UsageError(path + " holds messages of TYPES_VERSION " + std::to_string(version) + ", this build speaks " +
                     std::to_string(msg::TYPES_VERSION));
  std::vector<Record> out;
  std::size_t at = 16;
  bad = 0;
  cut_short = false;
  while (at < data.size()) {
    if (data.size() - at < 8) {
      cut_short = true;
      break;
    }
    const auto len = static_cast<std::size_t>(get_le(data.data() + at, 4));
    const auto crc = static_cast<std::uint32_t>(get_le(data.data() + at + 4, 4));
    if (data.size() - at - 8 < len) {
      cut_short = true;
      break;
    }
    const std::string_view body(data.data() + at + 8, len);
    at += 8 + len;
    if (len < 10 || crc32c(body) != crc) {
      ++bad;
      continue;
    }
    const auto tlen = static_cast<std::size_t>(get_le(body.data() + 8, 2));
    if (10 + tlen > len) {
      ++bad;
      continue;
    }
    out.push_back({get_le(body.data(), 8), std::string(body.substr(10, tlen)), std::string(body.substr(10 + tlen))});
  }
  return out;
}

int replay(const TopicToolOptions& t, const Options& o) {
  std::uint64_t bad = 0;
  bool cut_short = false;
  const auto records = read_records(t.replay, bad, cut_short);
  if (bad) spdlog::warn("{}: {} record(s) with a wrong checksum or layout skipped", t.replay, bad);
  if (cut_short) spdlog::warn("{}: the last record is cut short (the recorder was killed?): replaying up to it", t.replay);

  DiscoveryBook book;
  dds::Participant p(tool_domain(o, book, "skyforge_monitor_replay"));
  std::map<std::string, std::unique_ptr<Pub>> pubs;
  for (const auto& r : records) {
    if (pubs.count(r.topic)) continue;
    std::unique_ptr<Pub> pub;
    for_each_type([&](auto tag) {
      using T = typename decltype(tag)::type;
      if (!pub && r.topic == dds::TopicOf<T>::name) pub = std::make_unique<PubOf<T>>(p);
    });
    if (!pub) throw UsageError(t.replay + " holds topic '" + r.topic + "', which this build does not know");
    pubs.emplace(r.topic, std::move(pub));
  }
  // Discovery first, so that what is published is heard: up to 5 s for a reader on every topic.
  const Deadline discovery(5.0);
  auto all_matched = [&] {
    return std::all_of(pubs.begin(), pubs.end(), [](const auto& kv) { return kv.second->matched() > 0; });
  };
  while (!stop_requested() && !discovery.passed() && !all_matched()) std::this_thread::sleep_for(20ms);
  for (const auto& [topic, pub] : pubs)
    if (pub->matched() == 0) spdlog::warn("replay: no reader of {} yet; its samples may go unheard", topic);

  spdlog::info("replaying {} sample(s) of {} topic(s) from {} at {}x", records.size(), pubs.size(), t.replay,
               t.speed > 0 ? fmt::format("{:g}", t.speed) : std::string("full speed"));
  const auto t0 = Clock::now();
  std::uint64_t sent = 0, undecodable = 0;
  for (const auto& r : records) {
    if (stop_requested()) break;
    if (t.speed > 0) {
      const auto due = t0 + std::chrono::nanoseconds(static_cast<std::int64_t>(static_cast<double>(r.ns) / t.speed));
      std::this_thread::sleep_until(due);
    }
    if (pubs.at(r.topic)->publish(r.cdr))
      ++sent;
    else
      ++undecodable;
  }
  std::this_thread::sleep_for(200ms);  // let best-effort samples leave before the participant goes
  spdlog::info("replayed {} sample(s) in {:.1f} s ({} undecodable, {} bad records)", sent, seconds_since(t0),
               undecodable, bad);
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
  app.add_option("--record", o.record, "Record samples with their arrival times to FILE (until --duration/--count/Ctrl-C)");
  app.add_option("--topics", o.topics,
                 "With --record: the topics to record, comma separated, or 'all' (default: actor_stats, replay_stats, "
                 "learner_stats, curriculum_stage)")
      ->delimiter(',');
  app.add_option("--replay", o.replay, "Publish the samples of a --record FILE again on --domain, with their timing");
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
  if (!t.record.empty()) return record(t, o);
  return replay(t, o);
}

}  // namespace skyforge::monitor
