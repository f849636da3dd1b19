// dds_mcap: the MCAP writer and reader (monitor/include/skyforge/monitor/mcap.h). What is
// written reads back field for field across chunks; the file's layout is what the spec asks
// (trailing magic, footer, summary CRC, chunk and message indexes pointing at their records);
// a damaged chunk is skipped and counted, a file cut short or left by a killed writer reads up
// to its last whole chunk, and a file that is not MCAP is refused. (tests/dds/mcap_check.mjs
// checks the same files with the reference reader, @mcap/core.)
#include "skyforge/monitor/mcap.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace skyforge::mcap {
namespace {

namespace fs = std::filesystem;

struct Collected : Visitor {
  std::vector<Schema> schemas;
  std::vector<Channel> channels;
  struct Msg {
    std::uint16_t channel;
    std::uint32_t seq;
    std::uint64_t log, pub;
    std::string data;
  };
  std::vector<Msg> messages;
  std::vector<std::pair<std::string, KeyValues>> metadata;
  void on_schema(const Schema& s) override { schemas.push_back(s); }
  void on_channel(const Channel& c) override { channels.push_back(c); }
  void on_message(const Message& m) override {
    messages.push_back({m.channel_id, m.sequence, m.log_time, m.publish_time, std::string(m.data)});
  }
  void on_metadata(const std::string& n, const KeyValues& kv) override { metadata.emplace_back(n, kv); }
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
void spit(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}
std::uint64_t le(const std::string& s, std::size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(s.at(at + i))) << (8 * i);
  return v;
}

class McapTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("skyforge_mcap_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // 3 channels on 2 schemas, 300 messages of 0-199 bytes, chunks of about 2 KB.
  fs::path write_sample(const std::string& name, bool close = true) {
    const fs::path p = dir_ / name;
    Writer w(p.string(), {"", "skyforge-test", 2048});
    const auto s1 = w.add_schema("pkg::A", "omgidl", "module pkg { struct A { long x; }; };");
    const auto s2 = w.add_schema("pkg::B", "omgidl", "module pkg { struct B { double y; }; };");
    ids_ = {w.add_channel(s1, "a", "cdr", {{"qos", "reliable"}}), w.add_channel(s2, "b", "cdr", {}),
            w.add_channel(s1, "c", "cdr", {{"writer", "x"}, {"k", ""}})};
    for (int i = 0; i < 300; ++i) {
      const std::string data(static_cast<std::size_t>((i * 37) % 200), static_cast<char>('a' + i % 26));
      w.write(ids_[i % 3], static_cast<std::uint32_t>(i / 3), 1000 + 10 * i, 999 + 10 * i, data);
      if (i == 150) w.add_metadata("skyforge", {{"types_version", "7"}});
    }
    w.flush();
    messages_ = w.message_count();
    chunks_ = w.chunk_count();
    if (close) w.close();
    return p;
  }
  fs::path dir_;
  std::vector<std::uint16_t> ids_;
  std::uint64_t messages_ = 0;
  std::uint32_t chunks_ = 0;
};

TEST_F(McapTest, RoundTripsEveryRecord) {
  const auto p = write_sample("a.mcap");
  EXPECT_EQ(messages_, 300u);
  EXPECT_GT(chunks_, 10u);
  Collected c;
  const auto r = scan(p.string(), c);
  EXPECT_EQ(r.library, "skyforge-test");
  EXPECT_TRUE(r.data_end);
  EXPECT_TRUE(r.data_crc_ok);
  EXPECT_FALSE(r.cut_short);
  EXPECT_EQ(r.bad_chunks, 0u);
  EXPECT_EQ(r.chunks, chunks_);
  ASSERT_EQ(c.schemas.size(), 2u);
  EXPECT_EQ(c.schemas[1].name, "pkg::B");
  EXPECT_EQ(c.schemas[1].data, "module pkg { struct B { double y; }; };");
  ASSERT_EQ(c.channels.size(), 3u);
  EXPECT_EQ(c.channels[0].id, 1);
  EXPECT_EQ(c.channels[2].schema_id, 1);
  EXPECT_EQ(c.channels[2].metadata, (KeyValues{{"writer", "x"}, {"k", ""}}));
  ASSERT_EQ(c.messages.size(), 300u);
  for (int i = 0; i < 300; ++i) {
    const auto& m = c.messages[static_cast<std::size_t>(i)];
    EXPECT_EQ(m.channel, ids_[i % 3]);
    EXPECT_EQ(m.seq, static_cast<std::uint32_t>(i / 3));
    EXPECT_EQ(m.log, 1000u + 10u * i);
    EXPECT_EQ(m.pub, 999u + 10u * i);
    EXPECT_EQ(m.data, std::string(static_cast<std::size_t>((i * 37) % 200), static_cast<char>('a' + i % 26)));
  }
  ASSERT_EQ(c.metadata.size(), 1u);
  EXPECT_EQ(c.metadata[0].second.at("types_version"), "7");
}

// The bytes the spec asks for: magic at both ends, a footer whose summary CRC holds, chunk
// indexes at chunks and message indexes at message-index records whose offsets hit messages.
TEST_F(McapTest, SummaryIndexesPointAtTheirRecords) {
  const std::string f = slurp(write_sample("b.mcap"));
  ASSERT_GT(f.size(), 16u + 29u);
  EXPECT_EQ(f.substr(0, 8), std::string(kMagic, 8));
  EXPECT_EQ(f.substr(f.size() - 8), std::string(kMagic, 8));
  const std::size_t footer = f.size() - 8 - 29;
  ASSERT_EQ(f[footer], 0x02);
  EXPECT_EQ(le(f, footer + 1, 8), 20u);
  const auto summary_start = le(f, footer + 9, 8);
  const auto offsets_start = le(f, footer + 17, 8);
  const auto crc = static_cast<std::uint32_t>(le(f, footer + 25, 4));
  ASSERT_LT(summary_start, offsets_start);
  ASSERT_LT(offsets_start, footer);
  const auto want = static_cast<std::uint32_t>(
      ::crc32(0, reinterpret_cast<const Bytef*>(f.data() + summary_start), static_cast<uInt>(footer + 25 - summary_start)));
  EXPECT_EQ(crc, want);
  // The record before the summary is Data End, with the CRC of everything before it.
  const std::size_t data_end = summary_start - 13;
  ASSERT_EQ(f[data_end], 0x0F);
  EXPECT_EQ(static_cast<std::uint32_t>(le(f, data_end + 9, 4)),
            static_cast<std::uint32_t>(::crc32(0, reinterpret_cast<const Bytef*>(f.data()), static_cast<uInt>(data_end))));
  // Walk the summary: every chunk index names a chunk record and message-index records whose
  // entries point at message records of that channel inside the chunk.
  std::size_t at = summary_start, chunk_indexes = 0, message_entries = 0;
  bool statistics = false;
  std::map<int, int> offset_groups;
  while (at < footer) {
    const auto op = static_cast<unsigned char>(f[at]);
    const auto len = le(f, at + 1, 8);
    const std::size_t c = at + 9;
    if (op == 0x08) {
      ++chunk_indexes;
      const auto chunk_at = le(f, c + 16, 8), chunk_len = le(f, c + 24, 8);
      ASSERT_EQ(f.at(chunk_at), 0x06);
      EXPECT_EQ(le(f, chunk_at + 1, 8) + 9, chunk_len);
      const std::size_t records_at = chunk_at + 9 + 8 + 8 + 8 + 4 + 4 + 8;  // times, size, crc, "" , length
      const auto map_len = le(f, c + 32, 4);
      for (std::size_t e = c + 36; e < c + 36 + map_len; e += 10) {
        const auto channel = le(f, e, 2);
        const auto index_at = le(f, e + 2, 8);
        ASSERT_EQ(f.at(index_at), 0x07);
        EXPECT_EQ(le(f, index_at + 9, 2), channel);
        const auto entries = le(f, index_at + 11, 4);
        for (std::size_t k = index_at + 15; k < index_at + 15 + entries; k += 16) {
          const auto msg = records_at + le(f, k + 8, 8);
          ASSERT_EQ(f.at(msg), 0x05);
          EXPECT_EQ(le(f, msg + 9, 2), channel);
          EXPECT_EQ(le(f, msg + 15, 8), le(f, k, 8));  // the entry's log time is the message's
          ++message_entries;
        }
      }
    } else if (op == 0x0B) {
      statistics = true;
      EXPECT_EQ(le(f, c, 8), 300u);
      EXPECT_EQ(le(f, c + 8, 2), 2u);
      EXPECT_EQ(le(f, c + 10, 4), 3u);
      EXPECT_EQ(le(f, c + 18, 4), 1u);  // metadata
      EXPECT_EQ(le(f, c + 22, 4), chunks_);
      EXPECT_EQ(le(f, c + 26, 8), 1000u);
      EXPECT_EQ(le(f, c + 34, 8), 1000u + 10u * 299u);
    } else if (op == 0x0E) {
      const auto group = static_cast<unsigned char>(f[c]);
      ++offset_groups[group];
      EXPECT_EQ(static_cast<unsigned char>(f.at(le(f, c + 1, 8))), group);
    }
    at = c + len;
  }
  EXPECT_EQ(at, footer);
  EXPECT_EQ(chunk_indexes, chunks_);
  EXPECT_EQ(message_entries, 300u);
  EXPECT_TRUE(statistics);
  EXPECT_EQ(offset_groups, (std::map<int, int>{{0x03, 1}, {0x04, 1}, {0x08, 1}, {0x0B, 1}, {0x0D, 1}}));
}

TEST_F(McapTest, DamagedChunkIsSkippedAndCounted) {
  const auto p = write_sample("c.mcap");
  std::string f = slurp(p);
  // The first chunk (walking the top-level records); flip a byte of its records, which start
  // after its 49 bytes of record head and fixed fields.
  std::size_t chunk_at = 8;
  while (chunk_at < f.size() && f[chunk_at] != 0x06) chunk_at += 9 + le(f, chunk_at + 1, 8);
  ASSERT_EQ(f.at(chunk_at), 0x06);
  f[chunk_at + 49 + 30] ^= 0x5a;
  spit(dir_ / "flip.mcap", f);
  Collected c;
  const auto r = scan((dir_ / "flip.mcap").string(), c);
  EXPECT_EQ(r.bad_chunks, 1u);
  EXPECT_EQ(r.chunks, chunks_ - 1);
  EXPECT_GT(c.messages.size(), 250u);
  EXPECT_LT(c.messages.size(), 300u);
  EXPECT_FALSE(r.data_crc_ok);  // the data section's CRC sees the flip too
  EXPECT_EQ(c.channels.size(), 3u);  // channels live outside chunks: none is lost with it
}

TEST_F(McapTest, CutShortOrKilledReadsUpToTheLastWholeChunk) {
  const auto p = write_sample("d.mcap");
  const std::string f = slurp(p);
  spit(dir_ / "cut.mcap", f.substr(0, f.size() / 2));
  Collected c;
  const auto r = scan((dir_ / "cut.mcap").string(), c);
  EXPECT_TRUE(r.cut_short);
  EXPECT_FALSE(r.data_end);
  EXPECT_GT(c.messages.size(), 50u);
  EXPECT_LT(c.messages.size(), 250u);
  for (std::size_t i = 0; i < c.messages.size(); ++i) EXPECT_EQ(c.messages[i].log, 1000u + 10u * i);

  // A writer that flushed and then died (never closed): everything flushed is there.
  const auto killed = dir_ / "killed.mcap";
  {
    Writer w(killed.string(), {});
    const auto ch = w.add_channel(0, "t", "cdr", {});
    for (int i = 0; i < 5; ++i) w.write(ch, i, i, i, "x");
    w.flush();
    const std::string snapshot = slurp(killed);
    spit(dir_ / "snapshot.mcap", snapshot);  // the file as a kill -9 would leave it
  }
  Collected k;
  const auto rk = scan((dir_ / "snapshot.mcap").string(), k);
  EXPECT_TRUE(rk.cut_short);
  EXPECT_EQ(k.messages.size(), 5u);
}

TEST_F(McapTest, RefusesWhatIsNotMcapAndWritesNothingAfterClose) {
  spit(dir_ / "junk", "definitely not an mcap file");
  Collected c;
  EXPECT_FALSE(is_mcap((dir_ / "junk").string()));
  EXPECT_THROW(scan((dir_ / "junk").string(), c), McapError);
  EXPECT_THROW(scan((dir_ / "missing").string(), c), McapError);
  EXPECT_THROW(Writer((dir_ / "no_dir" / "x.mcap").string(), {}), McapError);
  Writer w((dir_ / "e.mcap").string(), {});
  EXPECT_THROW(w.write(1, 0, 0, 0, "x"), McapError);  // no such channel
  EXPECT_THROW(w.add_channel(4, "t", "cdr", {}), McapError);  // no such schema
  w.close();
  EXPECT_THROW(w.add_schema("a", "b", "c"), McapError);
  EXPECT_TRUE(is_mcap((dir_ / "e.mcap").string()));
  const auto r = scan((dir_ / "e.mcap").string(), c);
  EXPECT_TRUE(r.data_end);
  EXPECT_EQ(r.messages, 0u);
}

}  // namespace
}  // namespace skyforge::mcap
