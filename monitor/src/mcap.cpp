#include "skyforge/monitor/mcap.h"

#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <tuple>

namespace skyforge::mcap {
namespace {

enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

std::uint32_t crc32_extend(std::uint32_t crc, std::string_view bytes) {
  // zlib's crc32 takes a uInt length: feed it in pieces that fit.
  constexpr std::size_t kPiece = 1u << 30;
  while (!bytes.empty()) {
    const std::size_t n = std::min(bytes.size(), kPiece);
    crc = static_cast<std::uint32_t>(
        ::crc32(crc, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(n)));
    bytes.remove_prefix(n);
  }
  return crc;
}

// ---- encoding ----

template <class U>
void put_le(std::string& s, U v) {
  for (std::size_t i = 0; i < sizeof(U); ++i) s += static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xff);
}
void put_string(std::string& s, std::string_view v) {
  put_le<std::uint32_t>(s, static_cast<std::uint32_t>(v.size()));
  s.append(v);
}
void put_map(std::string& s, const KeyValues& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    put_string(body, k);
    put_string(body, v);
  }
  put_string(s, body);
}
// One record: opcode, u64 content length, content.
std::string record(Op op, std::string_view content) {
  std::string r;
  r.reserve(9 + content.size());
  r += static_cast<char>(op);
  put_le<std::uint64_t>(r, content.size());
  r.append(content);
  return r;
}
std::string schema_record(const Schema& s) {
  std::string c;
  put_le<std::uint16_t>(c, s.id);
  put_string(c, s.name);
  put_string(c, s.encoding);
  put_string(c, s.data);
  return record(kSchema, c);
}
std::string channel_record(const Channel& ch) {
  std::string c;
  put_le<std::uint16_t>(c, ch.id);
  put_le<std::uint16_t>(c, ch.schema_id);
  put_string(c, ch.topic);
  put_string(c, ch.message_encoding);
  put_map(c, ch.metadata);
  return record(kChannel, c);
}

// ---- decoding: a cursor over one record's content; every read checks the bounds ----

class Cursor {
 public:
  explicit Cursor(std::string_view s) : s_(s) {}
  bool ok() const { return ok_; }
  std::size_t left() const { return s_.size() - at_; }
  template <class U>
  U le() {
    if (!need(sizeof(U))) return 0;
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(U); ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(s_[at_ + i])) << (8 * i);
    at_ += sizeof(U);
    return static_cast<U>(v);
  }
  std::string_view bytes(std::uint64_t n) {
    if (!need(n)) return {};
    auto v = s_.substr(at_, n);
    at_ += n;
    return v;
  }
  std::string string() { return std::string(bytes(le<std::uint32_t>())); }
  KeyValues map() {
    KeyValues m;
    Cursor inner(bytes(le<std::uint32_t>()));
    while (ok_ && inner.ok() && inner.left() > 0) {
      std::string k = inner.string();
      std::string v = inner.string();
      if (inner.ok()) m.emplace(std::move(k), std::move(v));
    }
    ok_ = ok_ && inner.ok();
    return m;
  }
  std::string_view rest() { return bytes(left()); }

 private:
  bool need(std::uint64_t n) {
    if (!ok_ || n > left()) ok_ = false;
    return ok_;
  }
  std::string_view s_;
  std::size_t at_ = 0;
  bool ok_ = true;
};

}  // namespace

// ---- Writer ----

Writer::Writer(const std::string& path, Options options) : opt_(std::move(options)), path_(path) {
  out_.open(path, std::ios::binary | std::ios::trunc);
  if (!out_) throw McapError("cannot write " + path);
  put(std::string_view(kMagic, sizeof kMagic));
  std::string c;
  put_string(c, opt_.profile);
  put_string(c, opt_.library);
  put(record(kHeader, c));
}

Writer::~Writer() {
  if (closed_) return;
  try {
    close();
  } catch (...) {  // a destructor does not throw; close() reports the same error to a caller that asks
  }
}

void Writer::check_open() const {
  if (closed_) throw McapError(path_ + ": the MCAP writer is closed");
}

void Writer::put(std::string_view bytes) {
  out_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out_) throw McapError("cannot write " + path_);
  data_crc_ = crc32_extend(data_crc_, bytes);
  offset_ += bytes.size();
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  check_open();
  if (schemas_.size() >= std::numeric_limits<std::uint16_t>::max() - 1) throw McapError(path_ + ": too many schemas");
  Schema s{static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, data};
  put(schema_record(s));
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                                  const KeyValues& metadata) {
  check_open();
  if (schema_id > schemas_.size()) throw McapError(path_ + ": channel " + topic + " names an unknown schema");
  if (channels_.size() >= std::numeric_limits<std::uint16_t>::max() - 1) throw McapError(path_ + ": too many channels");
  // Channel ids start at 1, so that a zero id is never a valid one.
  Channel ch{static_cast<std::uint16_t>(channels_.size() + 1), schema_id, topic, message_encoding, metadata};
  put(channel_record(ch));
  channels_.push_back(std::move(ch));
  return channels_.back().id;
}

void Writer::write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time, std::uint64_t publish_time,
                   std::string_view data) {
  check_open();
  if (channel_id == 0 || channel_id > channels_.size())
    throw McapError(path_ + ": a message on unknown channel " + std::to_string(channel_id));
  std::string c;
  c.reserve(22 + data.size());
  put_le<std::uint16_t>(c, channel_id);
  put_le<std::uint32_t>(c, sequence);
  put_le<std::uint64_t>(c, log_time);
  put_le<std::uint64_t>(c, publish_time);
  c.append(data);
  if (chunk_.empty()) chunk_start_ = chunk_end_ = log_time;
  chunk_start_ = std::min(chunk_start_, log_time);
  chunk_end_ = std::max(chunk_end_, log_time);
  chunk_messages_[channel_id].emplace_back(log_time, chunk_.size());
  chunk_ += record(kMessage, c);
  if (message_count_ == 0) first_time_ = last_time_ = log_time;
  first_time_ = std::min(first_time_, log_time);
  last_time_ = std::max(last_time_, log_time);
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= opt_.chunk_bytes) end_chunk();
}

void Writer::add_metadata(const std::string& name, const KeyValues& metadata) {
  check_open();
  end_chunk();  // keep the file in time order: what came before it is written before it
  std::string c;
  put_string(c, name);
  put_map(c, metadata);
  const std::string r = record(kMetadata, c);
  metadata_index_.push_back({name, {offset_, r.size()}});
  put(r);
}

void Writer::end_chunk() {
  if (chunk_.empty()) return;
  ChunkIndex ix{chunk_start_, chunk_end_, offset_, 0, {}, 0, chunk_.size()};
  std::string c;
  put_le<std::uint64_t>(c, chunk_start_);
  put_le<std::uint64_t>(c, chunk_end_);
  put_le<std::uint64_t>(c, chunk_.size());
  put_le<std::uint32_t>(c, crc32_extend(0, chunk_));
  put_string(c, "");  // no compression
  put_le<std::uint64_t>(c, chunk_.size());
  c += chunk_;
  const std::string r = record(kChunk, c);
  ix.length = r.size();
  put(r);
  const std::uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_messages_) {
    std::string m;
    put_le<std::uint16_t>(m, channel);
    put_le<std::uint32_t>(m, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, at] : entries) {
      put_le<std::uint64_t>(m, t);
      put_le<std::uint64_t>(m, at);
    }
    ix.index_offsets[channel] = offset_;
    put(record(kMessageIndex, m));
  }
  ix.index_length = offset_ - index_start;
  chunk_indexes_.push_back(std::move(ix));
  chunk_.clear();
  chunk_messages_.clear();
}

void Writer::flush() {
  check_open();
  end_chunk();
  out_.flush();
  if (!out_) throw McapError("cannot write " + path_);
}

void Writer::close() {
  check_open();
  end_chunk();
  std::string end;
  put_le<std::uint32_t>(end, data_crc_);
  put(record(kDataEnd, end));

  // The summary: each group of records with one opcode, then a Summary Offset per group.
  const std::uint64_t summary_start = offset_;
  std::string summary;
  std::vector<std::tuple<Op, std::uint64_t, std::uint64_t>> groups;
  auto group = [&](Op op, auto&& fill) {
    const std::uint64_t start = summary_start + summary.size();
    fill();
    const std::uint64_t length = summary_start + summary.size() - start;
    if (length > 0) groups.emplace_back(op, start, length);
  };
  group(kSchema, [&] {
    for (const auto& s : schemas_) summary += schema_record(s);
  });
  group(kChannel, [&] {
    for (const auto& ch : channels_) summary += channel_record(ch);
  });
  group(kChunkIndex, [&] {
    for (const auto& ix : chunk_indexes_) {
      std::string c;
      put_le<std::uint64_t>(c, ix.start_time);
      put_le<std::uint64_t>(c, ix.end_time);
      put_le<std::uint64_t>(c, ix.offset);
      put_le<std::uint64_t>(c, ix.length);
      put_le<std::uint32_t>(c, static_cast<std::uint32_t>(ix.index_offsets.size() * 10));
      for (const auto& [channel, at] : ix.index_offsets) {
        put_le<std::uint16_t>(c, channel);
        put_le<std::uint64_t>(c, at);
      }
      put_le<std::uint64_t>(c, ix.index_length);
      put_string(c, "");
      put_le<std::uint64_t>(c, ix.size);  // compressed size: the same, uncompressed
      put_le<std::uint64_t>(c, ix.size);
      summary += record(kChunkIndex, c);
    }
  });
  group(kMetadataIndex, [&] {
    for (const auto& [name, where] : metadata_index_) {
      std::string c;
      put_le<std::uint64_t>(c, where.first);
      put_le<std::uint64_t>(c, where.second);
      put_string(c, name);
      summary += record(kMetadataIndex, c);
    }
  });
  group(kStatistics, [&] {
    std::string c;
    put_le<std::uint64_t>(c, message_count_);
    put_le<std::uint16_t>(c, static_cast<std::uint16_t>(schemas_.size()));
    put_le<std::uint32_t>(c, static_cast<std::uint32_t>(channels_.size()));
    put_le<std::uint32_t>(c, 0);  // attachments
    put_le<std::uint32_t>(c, static_cast<std::uint32_t>(metadata_index_.size()));
    put_le<std::uint32_t>(c, static_cast<std::uint32_t>(chunk_indexes_.size()));
    put_le<std::uint64_t>(c, first_time_);
    put_le<std::uint64_t>(c, last_time_);
    put_le<std::uint32_t>(c, static_cast<std::uint32_t>(channel_counts_.size() * 10));
    for (const auto& [channel, n] : channel_counts_) {
      put_le<std::uint16_t>(c, channel);
      put_le<std::uint64_t>(c, n);
    }
    summary += record(kStatistics, c);
  });
  const std::uint64_t offsets_start = summary_start + summary.size();
  for (const auto& [op, start, length] : groups) {
    std::string c;
    put_le<std::uint8_t>(c, op);
    put_le<std::uint64_t>(c, start);
    put_le<std::uint64_t>(c, length);
    summary += record(kSummaryOffset, c);
  }
  // The footer; its CRC covers the summary and the footer up to the CRC field.
  std::string footer;
  footer += static_cast<char>(kFooter);
  put_le<std::uint64_t>(footer, 20);
  put_le<std::uint64_t>(footer, summary_start);
  put_le<std::uint64_t>(footer, offsets_start);
  const std::uint32_t summary_crc = crc32_extend(crc32_extend(0, summary), footer);
  put_le<std::uint32_t>(footer, summary_crc);
  put(summary);
  put(footer);
  put(std::string_view(kMagic, sizeof kMagic));
  out_.close();
  closed_ = true;
  if (!out_) throw McapError("cannot write " + path_);
}

// ---- reading ----

bool is_mcap(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[sizeof kMagic] = {};
  return in.read(magic, sizeof magic) && std::memcmp(magic, kMagic, sizeof kMagic) == 0;
}

namespace {

// Record contents decoded; false when malformed.
bool decode(std::string_view content, Schema& s) {
  Cursor c(content);
  s.id = c.le<std::uint16_t>();
  s.name = c.string();
  s.encoding = c.string();
  s.data = c.string();
  return c.ok();
}
bool decode(std::string_view content, Channel& ch) {
  Cursor c(content);
  ch.id = c.le<std::uint16_t>();
  ch.schema_id = c.le<std::uint16_t>();
  ch.topic = c.string();
  ch.message_encoding = c.string();
  ch.metadata = c.map();
  return c.ok();
}
bool decode(std::string_view content, Message& m) {
  Cursor c(content);
  m.channel_id = c.le<std::uint16_t>();
  m.sequence = c.le<std::uint32_t>();
  m.log_time = c.le<std::uint64_t>();
  m.publish_time = c.le<std::uint64_t>();
  m.data = c.rest();
  return c.ok();
}

// Hands decoded records to the visitor, in order, keeping the channels defined so far.
struct Dispatch {
  Visitor& visitor;
  ScanResult& result;
  std::map<std::uint16_t, bool> channels;

  void schema(const Schema& s) {
    if (s.id != 0) visitor.on_schema(s);  // id 0 is invalid: ignored, as the spec says
  }
  void channel(const Channel& ch) {
    channels[ch.id] = true;
    visitor.on_channel(ch);
  }
  void message(const Message& m) {
    if (!channels.count(m.channel_id)) {
      ++result.orphan_messages;
      return;
    }
    visitor.on_message(m);
    ++result.messages;
  }
  // The records of an uncompressed chunk body: all of them, or none when one is malformed.
  bool chunk(std::string_view records) {
    struct Item {
      std::uint8_t op;
      Schema s;
      Channel ch;
      Message m;
    };
    std::vector<Item> items;
    Cursor c(records);
    while (c.ok() && c.left() > 0) {
      Item it{c.le<std::uint8_t>(), {}, {}, {}};
      const auto content = c.bytes(c.le<std::uint64_t>());
      if (!c.ok()) return false;
      const bool good = it.op == kSchema    ? decode(content, it.s)
                        : it.op == kChannel ? decode(content, it.ch)
                        : it.op == kMessage ? decode(content, it.m)
                                            : true;  // other records in a chunk: skipped
      if (!good) return false;
      items.push_back(std::move(it));
    }
    for (const auto& it : items) {
      if (it.op == kSchema) schema(it.s);
      else if (it.op == kChannel) channel(it.ch);
      else if (it.op == kMessage) message(it.m);
    }
    return true;
  }
};

}  // namespace

ScanResult scan(const std::string& path, Visitor& visitor) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw McapError("cannot read " + path);
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::uint64_t>(in.tellg());
  in.seekg(0);
  char magic[sizeof kMagic] = {};
  if (!in.read(magic, sizeof magic) || std::memcmp(magic, kMagic, sizeof kMagic) != 0)
    throw McapError(path + " is not an MCAP file (no MCAP magic)");
  ScanResult result;
  Dispatch dispatch{visitor, result, {}};
  std::uint32_t crc = crc32_extend(0, std::string_view(magic, sizeof magic));
  std::uint64_t at = sizeof kMagic;
  std::string content;
  bool first = true;
  while (true) {
    char head[9];
    if (size - at < sizeof head) {
      result.cut_short = true;
      break;
    }
    in.read(head, sizeof head);
    const auto op = static_cast<std::uint8_t>(head[0]);
    std::uint64_t len = 0;
    for (int i = 0; i < 8; ++i) len |= static_cast<std::uint64_t>(static_cast<unsigned char>(head[1 + i])) << (8 * i);
    if (len > size - at - sizeof head) {
      result.cut_short = true;
      break;
    }
    content.resize(len);
    in.read(content.data(), static_cast<std::streamsize>(len));
    if (!in) throw McapError("cannot read " + path);
    if (first && op != kHeader) throw McapError(path + " is not an MCAP file (no header record after the magic)");
    if (op == kDataEnd) {
      Cursor c(content);
      const auto stored = c.le<std::uint32_t>();
      result.data_crc_ok = !c.ok() || stored == 0 || stored == crc;
      result.data_end = true;
      break;
    }
    crc = crc32_extend(crc32_extend(crc, std::string_view(head, sizeof head)), content);
    at += sizeof head + len;
    if (first) {
      Cursor c(content);
      result.profile = c.string();
      result.library = c.string();
      first = false;
      continue;
    }
    switch (op) {
      case kSchema: {
        Schema s;
        decode(content, s) ? dispatch.schema(s) : void(++result.bad_records);
        break;
      }
      case kChannel: {
        Channel ch;
        decode(content, ch) ? dispatch.channel(ch) : void(++result.bad_records);
        break;
      }
      case kMessage: {
        Message m;
        decode(content, m) ? dispatch.message(m) : void(++result.bad_records);
        break;
      }
      case kMetadata: {
        Cursor c(content);
        const std::string name = c.string();
        const KeyValues kv = c.map();
        c.ok() ? visitor.on_metadata(name, kv) : void(++result.bad_records);
        break;
      }
      case kChunk: {
        Cursor c(content);
        c.le<std::uint64_t>();  // start and end times
        c.le<std::uint64_t>();
        const auto uncompressed_size = c.le<std::uint64_t>();
        const auto records_crc = c.le<std::uint32_t>();
        const std::string compression = c.string();
        const auto records = c.bytes(c.le<std::uint64_t>());
        if (c.ok() && !compression.empty())
          throw McapError(path + " holds chunks compressed with '" + compression +
                          "'; this reader reads uncompressed chunks only (mcap convert --compression none)");
        if (!c.ok() || records.size() != uncompressed_size || (records_crc != 0 && crc32_extend(0, records) != records_crc) ||
            !dispatch.chunk(records)) {
          ++result.bad_chunks;
          break;
        }
        ++result.chunks;
        break;
      }
      case kFooter:  // a file without Data End (allowed): the data section ends here
        result.data_end = true;
        return result;
      default:  // message indexes, attachments, private records: not needed to read the messages
        break;
    }
  }
  return result;
}

}  // namespace skyforge::mcap
