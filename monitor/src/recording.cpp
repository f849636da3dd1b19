#include "skyforge/monitor/recording.h"

#include <spdlog/spdlog.h>

#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "skyforge/common/checkpoint.h"
#include "skyforge/monitor/mcap.h"
#include "skyforge/common/process.h"
#include "skyforge/monitor/topic_taps.h"

namespace skyforge::monitor {
namespace {

using namespace std::chrono_literals;
using namespace taps;

constexpr char kLegacyMagic[8] = {'S', 'K', 'Y', 'R', 'E', 'C', '0', '1'};
constexpr double kChunkEverySeconds = 1.0;

// Log times: the Unix time of the recorder's start plus the steady time since, so they never go
// back within a file even when the wall clock is stepped.
class LogClock {
 public:
  std::uint64_t now_ns() const {
    return epoch_ns_ + static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0_).count());
  }

 private:
  Clock::time_point t0_ = Clock::now();
  std::uint64_t epoch_ns_ = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
};

std::string iso_time_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// ---- --record: samples into an MCAP file ----

class McapRecording {
 public:
  McapRecording(const std::string& path, const Options& o, dds::Participant& p, DiscoveryBook& book)
      : writer_(open(path)), p_(p), book_(book) {
    writer_.add_metadata("skyforge", {{"types_version", std::to_string(msg::TYPES_VERSION)},
                                      {"domain", std::to_string(o.domain)},
                                      {"participant_profile", o.profile},
                                      {"secure", o.security_dir.empty() ? "no" : "yes"},
                                      {"started", iso_time_now()}});
  }

  void write(const std::string& topic, const std::string& cdr, const PeerId& from) {
    auto& ch = channel(topic, from);
    ch.writers.insert(book_.name_of(from));
    const auto now = clock_.now_ns();
    writer_.write(ch.id, ch.sequence++, now, now, cdr);
    flush_if_due();
  }
  // Ends the chunk once it is kChunkEverySeconds old: what came before is then on disk.
  void flush_if_due() {
    if (Clock::now() < next_flush_) return;
    writer_.flush();
    next_flush_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(kChunkEverySeconds));
  }
  // The closing metadata (per topic: samples, writers, undecodable) and the summary.
  void close(const std::map<std::string, std::uint64_t>& undecodable) {
    mcap::KeyValues kv;
    for (const auto& [topic, ch] : channels_) {
      std::string writers;
      for (const auto& w : ch.writers) writers += (writers.empty() ? "" : ",") + w;
      kv[topic + ".samples"] = std::to_string(ch.sequence);
      kv[topic + ".writers"] = writers;
    }
    for (const auto& [topic, n] : undecodable) kv[topic + ".undecodable"] = std::to_string(n);
    kv["stopped"] = iso_time_now();
    writer_.add_metadata("skyforge_recording", kv);
    writer_.close();
  }
  const mcap::Writer& file() const { return writer_; }

 private:
  struct Channel {
    std::uint16_t id = 0;
    std::uint32_t sequence = 0;
    std::set<std::string> writers;
  };
  static mcap::Writer open(const std::string& path) {
    try {
      return mcap::Writer(path, {"", "skyforge_monitor (TYPES_VERSION " + std::to_string(msg::TYPES_VERSION) + ")", 1 << 20});
    } catch (const mcap::McapError& e) {
      throw UsageError(std::string("--record: ") + e.what());
    }
  }
  Channel& channel(const std::string& topic, const PeerId& first_writer) {
    auto it = channels_.find(topic);
    if (it != channels_.end()) return it->second;
    const TopicInfo& info = *topic_info(topic);  // a tap's topic: always in the table
    const std::string& type = info.type;
    auto schema = schemas_.find(type);
    if (schema == schemas_.end()) schema = schemas_.emplace(type, writer_.add_schema(type, "omgidl", dds::idl_source())).first;
    auto meta = dds::describe_writer_qos(p_, info.writer_profile);
    meta["dds_type"] = type;
    meta["writer"] = book_.name_of(first_writer);
    Channel ch;
    ch.id = writer_.add_channel(schema->second, topic, "cdr", meta);
    return channels_.emplace(topic, std::move(ch)).first->second;
  }

  mcap::Writer writer_;
  dds::Participant& p_;
  DiscoveryBook& book_;
  LogClock clock_;
  Clock::time_point next_flush_ = Clock::now() + 1s;
  std::map<std::string, std::uint16_t> schemas_;
  std::map<std::string, Channel> channels_;
};

// ---- --replay ----

class Pub {
 public:
  virtual ~Pub() = default;
  virtual int matched() const = 0;
  // Decodes `cdr` and publishes it; false when it does not decode.
  virtual bool publish(std::string_view cdr) = 0;
};

template <class T>
class PubOf final : public Pub {
  using Topic = dds::TopicOf<T>;

 public:
  explicit PubOf(dds::Participant& p) : writer_(p) {}
  int matched() const override { return writer_.matched(); }
  bool publish(std::string_view cdr) override {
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

std::unique_ptr<Pub> make_pub(dds::Participant& p, const std::string& topic) {
  std::unique_ptr<Pub> pub;
  for_each_type([&](auto tag) {
    using T = typename decltype(tag)::type;
    if (!pub && topic == dds::TopicOf<T>::name) pub = std::make_unique<PubOf<T>>(p);
  });
  return pub;
}

// Publishes samples at their recorded times (ns since the first), after waiting for readers.
class Replayer {
 public:
  Replayer(const Options& o, double speed) : p_(tool_domain(o, book_, "skyforge_monitor_replay")), speed_(speed) {}

  // A publisher for `topic` (a known topic name); false when this build does not know it.
  bool add(const std::string& topic) {
    if (pubs_.count(topic)) return true;
    auto pub = make_pub(p_, topic);
    if (!pub) return false;
    pubs_.emplace(topic, std::move(pub));
    return true;
  }
  // Discovery first, so that what is published is heard: up to 5 s for a reader on every topic.
  void wait_for_readers(std::size_t samples, const std::string& file) {
    const Deadline discovery(5.0);
    auto all_matched = [&] {
      return std::all_of(pubs_.begin(), pubs_.end(), [](const auto& kv) { return kv.second->matched() > 0; });
    };
    while (!stop_requested() && !discovery.passed() && !all_matched()) std::this_thread::sleep_for(20ms);
    for (const auto& [topic, pub] : pubs_)
      if (pub->matched() == 0) spdlog::warn("replay: no reader of {} yet; its samples may go unheard", topic);
    spdlog::info("replaying {} sample(s) of {} topic(s) from {} at {}", samples, pubs_.size(), file,
                 speed_ > 0 ? fmt::format("{:g}x", speed_) : std::string("full speed"));
    t0_ = Clock::now();
  }
  void publish(const std::string& topic, std::uint64_t ns, std::string_view cdr) {
    if (speed_ > 0)
      std::this_thread::sleep_until(t0_ + std::chrono::nanoseconds(static_cast<std::int64_t>(static_cast<double>(ns) / speed_)));
    pubs_.at(topic)->publish(cdr) ? ++sent_ : ++undecodable_;
  }
  void finish(std::uint64_t bad, const char* what) {
    std::this_thread::sleep_for(200ms);  // let best-effort samples leave before the participant goes
    spdlog::info("replayed {} sample(s) in {:.1f} s ({} undecodable, {} bad {})", sent_, seconds_since(t0_), undecodable_,
                 bad, what);
  }

 private:
  DiscoveryBook book_;
  dds::Participant p_;
  double speed_;
  std::map<std::string, std::unique_ptr<Pub>> pubs_;
  Clock::time_point t0_ = Clock::now();
  std::uint64_t sent_ = 0, undecodable_ = 0;
};

// An MCAP file's channels, schemas and Skyforge metadata (the first pass of a replay).
struct McapCatalogue : mcap::Visitor {
  std::map<std::uint16_t, mcap::Schema> schemas;
  std::map<std::uint16_t, mcap::Channel> channels;
  std::map<std::uint16_t, std::uint64_t> counts;
  std::string types_version;
  void on_schema(const mcap::Schema& s) override { schemas[s.id] = s; }
  void on_channel(const mcap::Channel& c) override { channels[c.id] = c; }
  void on_message(const mcap::Message& m) override { ++counts[m.channel_id]; }
  void on_metadata(const std::string& name, const mcap::KeyValues& kv) override {
    if (name == "skyforge" && kv.count("types_version")) types_version = kv.at("types_version");
  }
};

// The second pass: each message of a replayable channel, published at its time.
struct McapPublisher : mcap::Visitor {
  Replayer& replayer;
  const std::map<std::uint16_t, std::string>& topics;  // replayable channel id -> topic
  std::uint64_t first_ns = 0;
  bool started = false;
  McapPublisher(Replayer& r, const std::map<std::uint16_t, std::string>& t) : replayer(r), topics(t) {}
  void on_message(const mcap::Message& m) override {
    if (stop_requested()) return;
    auto it = topics.find(m.channel_id);
    if (it == topics.end()) return;
    if (!started) first_ns = m.log_time, started = true;
    replayer.publish(it->second, m.log_time >= first_ns ? m.log_time - first_ns : 0, m.data);
  }
};

mcap::ScanResult scan_or_refuse(const std::string& path, mcap::Visitor& v) {
  try {
    return mcap::scan(path, v);
  } catch (const mcap::McapError& e) {
    throw UsageError(std::string("--replay: ") + e.what());
  }
}

int replay_mcap(const TopicToolOptions& t, const Options& o) {
  McapCatalogue cat;
  const auto scanned = scan_or_refuse(t.replay, cat);
  if (!cat.types_version.empty() && cat.types_version != std::to_string(msg::TYPES_VERSION))
    throw UsageError(t.replay + " holds messages of TYPES_VERSION " + cat.types_version + ", this build speaks " +
                     std::to_string(msg::TYPES_VERSION));
  if (scanned.bad_chunks) spdlog::warn("{}: {} damaged chunk(s) skipped (a CRC that fails)", t.replay, scanned.bad_chunks);
  if (scanned.bad_records) spdlog::warn("{}: {} malformed record(s) skipped", t.replay, scanned.bad_records);
  if (scanned.cut_short)
    spdlog::warn("{}: the file ends early (the recorder was killed?): replaying what comes before", t.replay);

  Replayer replayer(o, t.speed);
  std::map<std::uint16_t, std::string> topics;
  std::uint64_t samples = 0;
  for (const auto& [id, ch] : cat.channels) {
    const std::string topic = ch.topic.substr(ch.topic.rfind('/', 0) == 0 ? 1 : 0);  // "/skyforge/x" too
    const auto schema = cat.schemas.find(ch.schema_id);
    const TopicInfo* info = topic_info(topic);
    const std::string type = info ? info->type : "";
    std::string why;
    if (!info)
      why = "a topic this build does not know";
    else if (ch.message_encoding != "cdr")
      why = "encoded as '" + ch.message_encoding + "', not cdr";
    else if (schema == cat.schemas.end() || schema->second.name != type)
      why = "not of type " + type;
    if (!why.empty()) {
      spdlog::warn("{}: channel '{}' skipped: {}", t.replay, ch.topic, why);
      continue;
    }
    replayer.add(topic);
    topics[id] = topic;
    samples += cat.counts[id];
  }
  if (topics.empty()) throw UsageError(t.replay + " holds no channel of a Skyforge topic");
  replayer.wait_for_readers(samples, t.replay);
  McapPublisher pub(replayer, topics);
  scan_or_refuse(t.replay, pub);
  replayer.finish(scanned.bad_chunks + scanned.bad_records, "chunks or records");
  return kExitOk;
}

// ---- --replay of the earlier SKYREC01 format ----

std::uint64_t get_le(const char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}

struct LegacyRecord {
  std::uint64_t ns = 0;
  std::string topic, cdr;
};

// Every well-formed record of the file, in order; counts the rest.
std::vector<LegacyRecord> read_legacy(const std::string& path, std::uint64_t& bad, bool& cut_short) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError("cannot read --replay file " + path);
  std::ostringstream buf;
  buf << in.rdbuf();
  const std::string data = buf.str();
  if (data.size() < 16 || std::memcmp(data.data(), kLegacyMagic, sizeof kLegacyMagic) != 0)
    throw UsageError(path + " is not a Skyforge recording (MCAP from skyforge_monitor --record, or SKYREC01)");
  const auto version = static_cast<std::uint32_t>(get_le(data.data() + 8, 4));
  if (version != msg::TYPES_VERSION)
    throw UsageError(path + " holds messages of TYPES_VERSION " + std::to_string(version) + ", this build speaks " +
                     std::to_string(msg::TYPES_VERSION));
  std::vector<LegacyRecord> out;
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

int replay_legacy(const TopicToolOptions& t, const Options& o) {
  std::uint64_t bad = 0;
  bool cut_short = false;
  const auto records = read_legacy(t.replay, bad, cut_short);
  if (bad) spdlog::warn("{}: {} record(s) with a wrong checksum or layout skipped", t.replay, bad);
  if (cut_short) spdlog::warn("{}: the last record is cut short (the recorder was killed?): replaying up to it", t.replay);
  Replayer replayer(o, t.speed);
  for (const auto& r : records)
    if (!replayer.add(r.topic)) throw UsageError(t.replay + " holds topic '" + r.topic + "', which this build does not know");
  replayer.wait_for_readers(records.size(), t.replay);
  for (const auto& r : records) {
    if (stop_requested()) break;
    replayer.publish(r.topic, r.ns, r.cdr);
  }
  replayer.finish(bad, "records");
  return kExitOk;
}

// `path`, or when a file is there already (an earlier recording, or a recorder restarted by
// launch.sh), the first free NAME.<n>.EXT: a recording is never overwritten.
std::string free_name(const std::string& path) {
  namespace fs = std::filesystem;
  if (!fs::exists(path)) return path;
  const fs::path p(path);
  for (int n = 1; n < 10000; ++n) {
    fs::path candidate = p.parent_path() / (p.stem().string() + "." + std::to_string(n) + p.extension().string());
    if (!fs::exists(candidate)) return candidate.string();
  }
  throw UsageError("--record: " + path + " and its numbered siblings all exist");
}

}  // namespace

int record_topics(const TopicToolOptions& t, const Options& o) {
  std::vector<std::string> topics;
  const bool all = t.topics.size() == 1 && t.topics[0] == "all";
  for (const auto& name : all ? all_topics() : t.topics.empty() ? default_record_topics() : t.topics)
    topics.push_back(resolve_topic(name));

  DiscoveryBook book;
  dds::Participant p(tool_domain(o, book, "skyforge_monitor_record"));
  const std::string path = free_name(t.record);
  if (path != t.record) spdlog::warn("--record: {} exists; recording to {} instead", t.record, path);
  McapRecording file(path, o, p, book);
  std::vector<std::unique_ptr<Tap>> taps;
  for (const auto& topic : topics) {
    try {
      taps.push_back(make_tap(p, topic));
    } catch (const dds::DdsError& e) {  // secure mode: a topic outside the monitor's permissions
      spdlog::warn("--record: cannot read {} ({}): not recorded", topic, e.what());
    }
  }
  if (taps.empty()) throw UsageError("--record: none of the topics can be read");
  spdlog::info("recording {} topic(s) to {} (MCAP)", taps.size(), path);
  const Deadline deadline(o.duration_s);
  const auto t0 = Clock::now();
  std::map<std::string, std::uint64_t> counts;
  std::uint64_t n = 0;
  std::string cdr;
  PeerId from{};
  while (!stop_requested() && !deadline.passed() && (t.count == 0 || static_cast<long>(n) < t.count)) {
    bool any = false;
    for (auto& tap : taps) {
      while ((t.count == 0 || static_cast<long>(n) < t.count) && tap->poll(0ms, false, nullptr, &cdr, &from)) {
        any = true;
        file.write(tap->topic(), cdr, from);
        ++counts[tap->topic()];
        ++n;
      }
    }
    if (!any) {
      file.flush_if_due();
      std::this_thread::sleep_for(2ms);
    }
  }
  std::map<std::string, std::uint64_t> undecodable;
  for (const auto& tap : taps)
    if (tap->undecodable()) undecodable[tap->topic()] = tap->undecodable();
  file.close(undecodable);
  std::string summary;
  for (const auto& [topic, c] : counts) summary += fmt::format("{}{} {}", summary.empty() ? "" : ", ", topic, c);
  spdlog::info("recorded {} sample(s) in {:.1f} s to {} ({} bytes, {} chunk(s)){}", n, seconds_since(t0), path,
               file.file().bytes_written(), file.file().chunk_count(), summary.empty() ? "" : ": " + summary);
  return kExitOk;
}

int replay_recording(const TopicToolOptions& t, const Options& o) {
  if (mcap::is_mcap(t.replay)) return replay_mcap(t, o);
  return replay_legacy(t, o);
}

}  // namespace skyforge::monitor
