#include "skyforge/replay/snapshot_file.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/wire_format_lite.h>

#include <algorithm>

#include "skyforge/common/checkpoint.h"

namespace skyforge::replay {
namespace {

using google::protobuf::internal::WireFormatLite;
using google::protobuf::io::CodedInputStream;

constexpr int kReplayField = config::ReplaySnapshot::kReplayFieldNumber;
constexpr int kChunksField = config::ReplayState::kChunksFieldNumber;
constexpr std::uint32_t tag_of(int field) {
  return WireFormatLite::MakeTag(field, WireFormatLite::WIRETYPE_LENGTH_DELIMITED);
}

// Walks the fields at the stream's current level: each length-delimited field `wanted` is
// handed to `inside()` with the stream limited to it; any other field is copied to `others`
// (nullptr: skipped).
template <class Inside>
bool for_each_field(CodedInputStream& in, std::uint32_t wanted, google::protobuf::io::CodedOutputStream* others,
                    Inside&& inside) {
  for (std::uint32_t tag; (tag = in.ReadTag()) != 0;) {
    if (tag != wanted) {
      if (!(others ? WireFormatLite::SkipField(&in, tag, others) : WireFormatLite::SkipField(&in, tag))) return false;
      continue;
    }
    std::uint32_t len = 0;
    if (!in.ReadVarint32(&len)) return false;
    const auto limit = in.PushLimit(static_cast<int>(len));
    if (!inside() || in.BytesUntilLimit() != 0) return false;  // (inside read it all)
    in.PopLimit(limit);
  }
  return true;
}

// Pass 1: every field but the chunks.
bool read_small(CodedInputStream& in, config::ReplaySnapshot& small) {
  std::string rest, head;
  {
    google::protobuf::io::StringOutputStream rest_s(&rest), head_s(&head);
    google::protobuf::io::CodedOutputStream rest_out(&rest_s), head_out(&head_s);
    const bool ok = for_each_field(in, tag_of(kReplayField), &rest_out, [&] {
      return for_each_field(in, tag_of(kChunksField), &head_out, [&] { return in.Skip(in.BytesUntilLimit()); });
    });
    if (!ok) return false;
  }
  config::ReplayState header;
  if (!small.ParseFromString(rest) || !header.ParseFromString(head)) return false;
  *small.mutable_replay() = std::move(header);
  return true;
}

// Pass 2: each chunk, in order, one in memory at a time.
template <class Take>
bool read_chunks(CodedInputStream& in, Take&& take) {
  config::ReplayChunk chunk;
  return for_each_field(in, tag_of(kReplayField), nullptr, [&] {
    return for_each_field(in, tag_of(kChunksField), nullptr, [&] {
      chunk.Clear();
      if (!chunk.MergePartialFromCodedStream(&in)) return false;
      take(chunk);
      return true;
    });
  });
}

}  // namespace

void write_snapshot_file(const std::string& path, const config::ReplaySnapshot& snap, const ReplayBuffer& buffer,
                         std::uint64_t chunk_slots) {
  const config::ReplayState& head = snap.replay();
  config::ReplaySnapshot rest = snap;
  rest.clear_replay();
  config::ReplayState header = head;
  header.clear_chunks();
  const std::string rest_bytes = rest.SerializeAsString(), head_bytes = header.SerializeAsString();
  const std::uint64_t n = header.size();
  std::uint64_t replay_size = head_bytes.size();
  for (std::uint64_t first = 0; first < n; first += chunk_slots) {
    const std::uint64_t c = buffer.chunk_byte_size(first, std::min(chunk_slots, n - first));
    replay_size += length_delimited_key(kChunksField, c).size() + c;
  }
  const std::string replay_key = length_delimited_key(kReplayField, replay_size);
  SealedFileWriter out(path, "replay", rest_bytes.size() + replay_key.size() + replay_size);
  out.write(rest_bytes);
  out.write(replay_key);
  out.write(head_bytes);
  config::ReplayChunk chunk;  // reused: its arrays keep their capacity
  std::string bytes;
  for (std::uint64_t first = 0; first < n; first += chunk_slots) {
    const std::uint64_t count = std::min(chunk_slots, n - first);
    buffer.save_chunk(first, count, chunk);
    bytes.clear();
    chunk.AppendToString(&bytes);
    if (bytes.size() != buffer.chunk_byte_size(first, count))
      throw CheckpointError("replay snapshot: a chunk of " + std::to_string(bytes.size()) + " bytes, " +
                            std::to_string(buffer.chunk_byte_size(first, count)) + " expected");
    out.write(length_delimited_key(kChunksField, bytes.size()));
    out.write(bytes);
  }
  out.commit();
}

config::ReplaySnapshot read_snapshot_file(const std::string& path, ReplayBuffer& buffer,
                                          const std::function<void(const config::ReplaySnapshot&)>& check) {
  const SealedFileReader file(path, "replay");
  config::ReplaySnapshot snap;
  file.payload([&](CodedInputStream& in) { return read_small(in, snap); });
  check(snap);
  if (snap.replay().obs_size() > 0) {
    buffer.restore_state(snap.replay());  // flat
  } else {
    buffer.restore_begin(snap.replay());
    file.payload([&](CodedInputStream& in) {
      return read_chunks(in, [&](const config::ReplayChunk& c) { buffer.restore_chunk(c); });
    });
    buffer.restore_end();
  }
  return snap;
}

}  // namespace skyforge::replay
