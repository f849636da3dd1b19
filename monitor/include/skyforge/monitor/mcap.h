// MCAP files (https://mcap.dev/spec, major version 0): the container ROS 2 bags and Foxglove use
// for timestamped pub/sub messages. A small writer and a linear reader of our own, pure (no DDS,
// no clock): there is no MCAP library in Debian 12, and the part Skyforge needs is a few hundred
// lines that the reference readers check (tests/dds/mcap_check.mjs runs npm's @mcap/core on
// every file the tests write).
//
// Writer: the header; Schema, Channel and Metadata records in the data section as they are
// added; messages in uncompressed chunks (a chunk ends at `chunk_bytes` or on flush()), each
// followed by its Message Index records; on close() the Data End record (with the data
// section's CRC-32), a summary section (schemas, channels, chunk indexes, metadata indexes,
// statistics, each group indexed by a Summary Offset record), the footer (with the summary's
// CRC-32) and the closing magic, so indexed readers can seek. A file whose writer was killed
// ends after its last flushed chunk: linear readers (scan() here, @mcap/core's stream reader)
// read it up to there; indexed readers refuse it.
//
// Reader: scan() walks the data section record by record, inside chunks too, and stops at Data
// End. A chunk whose records fail their CRC-32 is skipped and counted, as is a malformed
// record inside a chunk; a file that ends inside a record is read up to it (cut_short). Only
// uncompressed chunks are read (the only kind written here): a compressed one is refused.
#pragma once

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace skyforge::mcap {

// A file that cannot be written, is not MCAP, or that this reader cannot read.
class McapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using KeyValues = std::map<std::string, std::string>;

struct Schema {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic, message_encoding;
  KeyValues metadata;
};

struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0;      // ns
  std::uint64_t publish_time = 0;  // ns
  std::string_view data;           // valid during the visitor's call only
};

// The 8 bytes every MCAP file starts and ends with.
inline constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

class Writer {
 public:
  struct Options {
    std::string profile;                 // the header's profile ("" or a well-known one, e.g. "ros2")
    std::string library = "skyforge";    // the header's library
    std::size_t chunk_bytes = 1 << 20;   // a chunk ends once its records reach this size
  };
  // Creates (truncates) `path`; throws McapError when it cannot.
  Writer(const std::string& path, Options options);
  // Closes the file if close() was not called (errors are swallowed: call close() to see them).
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Each returns the new record's id (1, 2, ...). Throws McapError on a failed write.
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const KeyValues& metadata);
  // A message on `channel_id` (from add_channel; McapError otherwise).
  void write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time, std::uint64_t publish_time,
             std::string_view data);
  void add_metadata(const std::string& name, const KeyValues& metadata);
  // Ends the open chunk (if it holds anything) and flushes the file: what was written so far
  // survives the writer being killed.
  void flush();
  // Writes the summary, the footer and the magic and closes the file; later calls throw.
  void close();

  std::uint64_t message_count() const { return message_count_; }
  std::uint32_t chunk_count() const { return static_cast<std::uint32_t>(chunk_indexes_.size()); }
  std::uint64_t bytes_written() const { return offset_; }

 private:
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
    std::uint64_t index_length, size;
  };
  void put(std::string_view bytes);  // to the file: offset and data-section CRC follow it
  void end_chunk();
  void check_open() const;

  Options opt_;
  std::ofstream out_;
  std::string path_;
  bool closed_ = false;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<std::pair<std::string, std::pair<std::uint64_t, std::uint64_t>>> metadata_index_;  // name, offset, length
  // The open chunk: its records, time range and per-channel (log_time, offset) index.
  std::string chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_messages_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::uint64_t message_count_ = 0, first_time_ = 0, last_time_ = 0;
};

// What scan() calls for each record it reads, in file order.
class Visitor {
 public:
  virtual ~Visitor() = default;
  virtual void on_schema(const Schema&) {}
  virtual void on_channel(const Channel&) {}
  virtual void on_message(const Message&) {}
  virtual void on_metadata(const std::string& /*name*/, const KeyValues&) {}
};

struct ScanResult {
  std::string profile, library;        // the header's
  std::uint64_t messages = 0;          // handed to the visitor
  std::uint64_t chunks = 0;            // read (good ones)
  std::uint64_t bad_chunks = 0;        // skipped: a CRC that fails or a malformed record inside
  std::uint64_t bad_records = 0;       // skipped: a malformed record outside a chunk
  std::uint64_t orphan_messages = 0;   // skipped: a channel that was never defined
  bool cut_short = false;              // the file ends inside a record or before Data End
  bool data_end = false;               // the Data End record was reached
  bool data_crc_ok = true;             // false when Data End's CRC does not match the bytes
};

// Whether `path` starts with the MCAP magic (false when it cannot be read).
bool is_mcap(const std::string& path);

// Reads `path` from its start to Data End. Throws McapError when it cannot be read, does not
// start with the magic and a header, or holds a compressed chunk.
ScanResult scan(const std::string& path, Visitor& visitor);

}  // namespace skyforge::mcap
